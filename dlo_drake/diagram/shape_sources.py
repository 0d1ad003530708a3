"""The registered shape sources' adders (dlo_drake.registry): each adds what gives the loop its
DLO points and returns its `ShapeSource` handles."""

from pydrake.systems.framework import DiagramBuilder

from dlo_drake.diagram.parts import PlantCamera, ShapeSource, ShapeSourceRequest
from dlo_drake.perception.camera import add_top_camera, centreline_height
from dlo_drake.perception.frame_faults import FrameFaultInjector, FrameFaults
from dlo_drake.perception.late_points import LatePoints
from dlo_drake.perception.vfp_system import VfpShapeSource


def add_ground_truth(builder: DiagramBuilder, request: ShapeSourceRequest) -> ShapeSource:
    """`!GroundTruth`: the loop sees the true points (nothing is added; with the time a
    measuring plant gives them), or, with a latency or noise, them as the `LatePoints` sensor
    reports them."""
    config = request.scenario.shape_source
    if config.ideal:
        return ShapeSource(dlo_points=request.true_points, shape_time=request.plant.shape_time)
    sensor = builder.AddNamedSystem(
        "late_points",
        LatePoints(request.true_points.size(), config.latency, config.noise, config.seed),
    )
    builder.Connect(request.true_points, sensor.GetInputPort("true_points"))
    return ShapeSource(
        dlo_points=sensor.GetOutputPort("dlo_points"),
        shape_time=sensor.GetOutputPort("shape_time") if config.latency > 0 else None,
    )


def add_camera(builder: DiagramBuilder, request: ShapeSourceRequest) -> ShapeSource:
    """`!Camera`: the camera's frames of the plant's DLO (as it is, `plant_dlo`), the faults
    injected into them if any, and the VFP on them (for the DLO as the controller assumes it).
    A plant with a scene of its own renders the frames (`Plant.camera`); otherwise a scene of
    the table, the DLO and a marker disk is added here."""
    scenario, plant = request.scenario, request.plant
    config = scenario.shape_source
    params, plant_params = scenario.dlo_params(), scenario.plant_dlo_params()
    period = scenario.controller.period
    frames = plant.camera or _add_table_scene(builder, request)
    color_image = frames.color_image
    if config.faults != FrameFaults():
        injector = builder.AddNamedSystem(
            "frame_faults",
            FrameFaultInjector(
                config.faults,
                frames.calibration,
                plant_params.num_points,
                period,
                config.marker_radius,
                plant_params.diameter,
            ),
        )
        builder.Connect(color_image, injector.GetInputPort("color_image"))
        builder.Connect(plant.dlo_points, injector.GetInputPort("dlo_points"))
        color_image = injector.GetOutputPort("color_image")
    vfp = builder.AddNamedSystem(
        "vfp",
        VfpShapeSource(
            frames.calibration,
            params.num_points,
            params.segment_length,
            frames.spacing_px,
            start_offset=frames.start_offset,
            period=period,
            config=config.vfp,
        ),
    )
    builder.Connect(color_image, vfp.GetInputPort("color_image"))
    return ShapeSource(
        dlo_points=vfp.GetOutputPort("dlo_points"),
        shape_valid=vfp.GetOutputPort("shape_valid"),
        vfp=vfp,
        color_image=color_image,
        calibration=frames.calibration,
    )


def _add_table_scene(builder: DiagramBuilder, request: ShapeSourceRequest) -> PlantCamera:
    """The camera's own scene of the plant's DLO lying on the table, rendered."""
    camera = request.scenario.shape_source
    params, plant_params = request.scenario.dlo_params(), request.scenario.plant_dlo_params()
    sensor = add_top_camera(
        builder, camera, plant_params, request.plant.dlo_points, request.plant.gripper_poses
    )
    calibration = camera.calibration(centreline_height(plant_params))
    return PlantCamera(
        color_image=sensor.GetOutputPort("color_image"),
        calibration=calibration,
        spacing_px=calibration.spacing_px(params.segment_length, camera.center),
        start_offset=0.5 * params.diameter,  # The capsule's end cap shows before c_1.
    )
