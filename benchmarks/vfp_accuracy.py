"""Accuracy of the VFP on rendered frames: the camera loop's estimate against the true points.

Renders the default top camera's frames (`shape_source: !Camera {}`: 1.3 m above the table,
640x480, f = 615 px, 2.1 mm pixels on the table) of DLO1 lying in each shape family at several
poses, runs what the camera shape source runs (`vfp.detect`, the centreline to metres, the
points at chord l_s from the clamp point) and prints the point errors in mm and px, with the
frames rendered at pixel centres only (pixel_samples 1) and with 2 x 2 and 3 x 3 samples
averaged per pixel (`shape_source.pixel_samples`; the default is 2) side by side, with the
median time to render a frame (the scene kept between frames, as in a running loop).

    .venv/bin/python benchmarks/vfp_accuracy.py [--json OUT]
"""

import argparse
import dataclasses
import json
import time

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

from dlo_drake.dlo import DLO1
from dlo_drake.perception import vfp
from dlo_drake.perception.camera import TopCamera, add_top_camera, centreline_height
from dlo_drake.perception.vfp_system import far_end_extension, points_from_centreline
from dlo_drake.plants.mass_spring import gripper_poses_from_points
from dlo_drake.scenario import Camera
from dlo_drake.shapes import FAMILIES, family_shape, mirror_across_chord

# (translation m, rotation rad, mirrored): the table's middle, turned both ways, shifted.
POSES = [((0.1, 0.0), 0.0, False), ((0.1, 0.0), 0.0, True), ((0.05, 0.25), -0.5, False),
         ((0.15, -0.3), 0.7, True)]  # fmt: skip


def shapes() -> list[tuple[str, np.ndarray]]:
    out = []
    for family in FAMILIES:
        for translation, rotation, mirrored in POSES:
            points = family_shape(
                family, DLO1.length, DLO1.num_points, translation=translation, rotation=rotation
            )
            if mirrored:
                points = mirror_across_chord(points)
            out.append((f"{family}{' mirrored' if mirrored else ''} @{translation}", points))
    return out


class Renderer:
    """The camera's scene of DLO1, kept between frames as in a running loop."""

    def __init__(self, camera: TopCamera):
        builder = DiagramBuilder()
        shape = builder.AddSystem(PassThrough(2 * DLO1.num_points))
        poses = builder.AddSystem(PassThrough(6))
        builder.ExportInput(shape.get_input_port(), "dlo_points")
        builder.ExportInput(poses.get_input_port(), "gripper_poses")
        self._frames = add_top_camera(
            builder, camera, DLO1, shape.get_output_port(), poses.get_output_port()
        )
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self.render_s: list[float] = []

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The BGR frame of DLO1 lying in `points`; the time it took is added to render_s."""
        self._diagram.GetInputPort("dlo_points").FixValue(self._context, points.reshape(-1))
        self._diagram.GetInputPort("gripper_poses").FixValue(
            self._context, gripper_poses_from_points(points)
        )
        start = time.perf_counter()
        port = self._frames.GetOutputPort("color_image")
        rgba = port.Eval(self._frames.GetMyContextFromRoot(self._context)).data
        self.render_s.append(time.perf_counter() - start)
        return np.ascontiguousarray(rgba[:, :, 2::-1])


def errors_m(camera: TopCamera, render: Renderer, points: np.ndarray) -> np.ndarray:
    """The N point errors (m) of the camera shape source on one frame."""
    calibration = camera.calibration(centreline_height(DLO1))
    result = vfp.detect(
        render(points), 2, calibration.spacing_px(DLO1.segment_length, camera.center)
    )
    offset = 0.5 * DLO1.diameter
    estimate = points_from_centreline(
        calibration.to_metres(result.path_px),
        DLO1.segment_length,
        DLO1.num_points,
        offset,
        far_end_extension(offset, DLO1.segment_length),
    )
    return np.linalg.norm(estimate - points, axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args()
    default = Camera()
    mm_per_px = 1000 * default.distance() / default.focal_px
    figures = {}
    print(f"{len(shapes())} frames, {mm_per_px:.2f} mm per px at the table")
    print("| pixel_samples | mean mm | max mm | mean px | max px | worst frame | render ms |")
    print("|---|---|---|---|---|---|---|")
    for samples in sorted({1, 2, 3, default.pixel_samples}):
        camera = dataclasses.replace(default, pixel_samples=samples)
        render = Renderer(camera)
        per_frame = [(name, errors_m(camera, render, points) * 1000) for name, points in shapes()]
        every = np.concatenate([e for _, e in per_frame])
        worst = max(per_frame, key=lambda item: item[1].max())[0]
        render_ms = 1000 * float(np.median(render.render_s[1:]))  # the first sets the renderer up
        figures[samples] = {
            "mean_mm": every.mean(),
            "max_mm": every.max(),
            "worst": worst,
            "render_ms_median": render_ms,
        }
        print(
            f"| {samples} | {every.mean():.2f} | {every.max():.2f} | {every.mean() / mm_per_px:.2f}"
            f" | {every.max() / mm_per_px:.2f} | {worst} | {render_ms:.1f} |"
        )
    if args.json:
        with open(args.json, "w") as stream:
            json.dump(figures, stream, indent=1)


if __name__ == "__main__":
    main()
