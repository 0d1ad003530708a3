"""`McapLogger`: the Drake system that writes the run log of a closed-loop Diagram.

Samples and iterations. A publish at tick t_k = k * period runs before the tick's updates (Drake
handles a step's publish events at its end, and the controller's and planner's periodic updates
at the start of the next step; the plant updates half a period later), so sample k holds exactly
what the controller solves with at t_k: the points and gripper poses, the target the planner
serves, the plan status [kappa, K, iterations] with iterations = the number of iterations
counted before t_k (k until the run is done), and the command and solver status of the previous
tick's solve (the command that moved the DLO to these points). "One metrics message per
iteration" means one per sample: sample k carries ``iteration`` k, the first (t = 0) carries 0.
`write_final` adds one last sample at the time the simulation stopped, unless that is the time of
the last tick sample (stopping at a tick, as the done monitor and the horizon do, leaves the
state that sample already holds). So a run that counted I iterations logs I + 1 samples and I + 1
metrics messages (iterations 0..I), also when it stopped mid-period (a plant failure half a
period after tick I - 1 is logged by `write_final` as the sample with iteration I).
"""

import typing
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from dlo_drake.io.mcap_writer import RunLogWriter
from dlo_drake.status import PlanStatus, SolverStatus

if typing.TYPE_CHECKING:
    from dlo_drake.perception.calibration import PlaneCalibration

__all__ = ["McapLogger"]


class McapLogger(LeafSystem):
    """Logs the closed loop to an MCAP file, one sample per control tick (see the module
    docstring for the sampling rule, `dlo_drake.io.mcap_schemas` for the topics).

    .. pydrake_system::

        name: McapLogger
        input_ports:
        - dlo_points
        - target_points
        - desired_points
        - gripper_poses
        - gripper_velocity_command
        - plan_status
        - solver_status
        - planned_shapes

    Ports: ``dlo_points``, ``target_points``, ``desired_points`` [x1, y1, ...] in m (2N);
    ``gripper_poses`` [x1, y1, phi1, x2, y2, phi2] in m and rad; ``gripper_velocity_command``
    (6) in m/s and rad/s; ``plan_status`` [kappa (1-based), K, total iterations];
    ``solver_status`` a `SolverStatus` [last solve time s, success 1/0, failed solves, held
    ticks, shape age s];
    ``planned_shapes`` (abstract) the (K, N, 2) np.ndarray of planned shapes in m.

    A periodic publish every ``period`` s from t = 0 writes a sample; `write_final` writes the
    state the simulation stopped in; `write_summary` then `close` finish the file (or use the
    logger as a context manager). The file is created by the constructor: one logger, one run.

    Args:
        path: the .mcap file to create (overwritten).
        num_points: N.
        period: the control period in s (the sampling period).
        scenario_yaml: the resolved scenario, as YAML text.
        frame_id: the frame of the points and the parent of the gripper frames.
        chunk_bytes, flush_interval_s: the chunk cutting policy, see RunLogWriter.
        camera: the calibration of the camera that feeds the loop: also log its input
            ``color_image`` (ImageRgba8U) on ``/camera/color`` each sample, and annotate it with
            ``dlo_points`` (the VFP's estimate; grey when input ``shape_valid`` is 0) and input
            ``true_dlo_points`` (2N, m) projected into the image.
    """

    VECTOR_INPUTS = (
        "dlo_points",
        "target_points",
        "desired_points",
        "gripper_poses",
        "gripper_velocity_command",
        "plan_status",
        "solver_status",
    )

    def __init__(
        self,
        path: str | Path,
        *,
        num_points: int,
        period: float,
        scenario_yaml: str,
        frame_id: str = "world",
        chunk_bytes: int = 256 * 1024,
        flush_interval_s: float = 1.0,
        camera: "PlaneCalibration | None" = None,
    ):
        super().__init__()
        sizes = (2 * num_points,) * 3 + (6, 6, len(PlanStatus.get_fields()))
        sizes += (len(SolverStatus.get_fields()),)
        self._vector_ports = [
            self.DeclareVectorInputPort(name, size)
            for name, size in zip(self.VECTOR_INPUTS, sizes, strict=True)
        ]
        self._shapes_port = self.DeclareAbstractInputPort(
            "planned_shapes", AbstractValue.Make(np.zeros((1, num_points, 2)))
        )
        self._camera = camera
        if camera is not None:
            self._image_port = self.DeclareAbstractInputPort(
                "color_image", AbstractValue.Make(ImageRgba8U())
            )
            self._true_points_port = self.DeclareVectorInputPort("true_dlo_points", 2 * num_points)
            self._shape_valid_port = self.DeclareVectorInputPort("shape_valid", 1)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self._log = RunLogWriter(
            path,
            num_points=num_points,
            scenario_yaml=scenario_yaml,
            frame_id=frame_id,
            period=period,
            chunk_bytes=chunk_bytes,
            flush_interval_s=flush_interval_s,
        )

    @property
    def path(self) -> Path:
        """The log file."""
        return self._log.path

    @property
    def writer(self) -> RunLogWriter:
        """The log's writer, for the systems that add topics to it (dlo_drake.io.arm_logger)."""
        return self._log

    def write_final(self, context) -> bool:
        """Log the state in `context` (the logger's or its root's) stamped with its time, unless
        that time is the last sample's. Returns whether a sample was written."""
        my_context = self._my_context(context)
        if self._log.last_time_ns == round(my_context.get_time() * 1e9):
            return False
        self._publish(my_context)
        return True

    def write_summary(self, summary: Mapping) -> None:
        """Add the run summary as metadata ``summary`` {"json": JSON text}; call before close."""
        self._log.write_summary(summary)

    def write_json_metadata(self, name: str, values: Mapping) -> None:
        """Add metadata `name` {"json": JSON text}; call before close."""
        self._log.write_json_metadata(name, values)

    @property
    def last_camera_frame(self):
        """The last camera frame logged, with its annotations (an AnnotatedFrame), or None."""
        return self._log.last_camera_frame

    def flush(self) -> None:
        """Cut the open chunk and hand it to the OS."""
        self._log.flush()

    def close(self) -> None:
        """Finish and close the file; idempotent."""
        self._log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def _my_context(self, context):
        try:
            self.ValidateContext(context)
            return context
        except RuntimeError:
            return self.GetMyContextFromRoot(context)

    def _publish(self, context):
        points, target, desired, poses, command, plan_status, solver_status = (
            port.Eval(context) for port in self._vector_ports
        )
        self._log.write_sample(
            context.get_time(),
            points=points,
            target=target,
            desired=desired,
            planned_shapes=self._shapes_port.Eval(context),
            gripper_poses=poses,
            command=command,
            plan_status=plan_status,
            solver_status=solver_status,
        )
        if self._camera is not None:
            image = self._image_port.Eval(context)
            if image.width() > 0 and image.height() > 0:  # An empty image: no frame arrived.
                bgr = np.ascontiguousarray(image.data[:, :, 2::-1])
                self._log.write_image(context.get_time(), bgr)
            to_pixels = self._camera.to_pixels
            self._log.write_image_annotations(
                context.get_time(),
                to_pixels(points.reshape(-1, 2)),
                to_pixels(self._true_points_port.Eval(context).reshape(-1, 2)),
                shape_valid=self._shape_valid_port.Eval(context)[0] > 0.5,
            )
