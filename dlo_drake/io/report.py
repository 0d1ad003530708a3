"""Figures and a table of a run, from its RunRecord (in memory or read back from its log)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # Headless: reports are written to files, never shown.
import matplotlib.pyplot as plt
import numpy as np

from dlo_drake.io.mcap_schemas import AnnotatedFrame
from dlo_drake.io.run_record import RunRecord


def plot_shapes(record: RunRecord, path: Path) -> None:
    """The shapes in the paper's style: initial red, intermediary blue, desired green, final
    black; equal axes in metres."""
    figure, axes = plt.subplots(figsize=(6.5, 5.5))
    for index, shape in enumerate(record.planned_shapes[:-1]):
        axes.plot(
            *shape.T,
            color="tab:blue",
            lw=0.6,
            alpha=0.35,
            label="intermediary" if index == 0 else None,
        )
    axes.plot(*record.points[0].T, "o-", color="red", ms=4, label="initial")
    axes.plot(*record.desired.T, "s-", color="green", ms=4, label="desired")
    axes.plot(*record.points[-1].T, ".-", color="black", ms=5, label="final")
    for pose, name in ((record.gripper_poses[-1][:3], "1"), (record.gripper_poses[-1][3:], "2")):
        axes.annotate(
            f"gripper {name}", pose[:2], fontsize=7, xytext=(4, 4), textcoords="offset points"
        )
    axes.set_aspect("equal")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_title(_title(record))
    axes.legend(loc="best", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_error(record: RunRecord, path: Path) -> None:
    """e_mean to the desired shape and to the current target per control iteration, with the
    convergence threshold; the target index kappa on a second axis."""
    iterations = np.array([m["iteration"] for m in record.metrics])
    figure, axes = plt.subplots(figsize=(7, 4))
    axes.semilogy(
        iterations, [m["e_mean_m"] * 1e3 for m in record.metrics], label="e_mean to desired"
    )
    axes.semilogy(
        iterations,
        [m["e_target_m"] * 1e3 for m in record.metrics],
        lw=0.8,
        label="e_mean to current target",
    )
    if record.summary:
        axes.axhline(record.summary.threshold_m * 1e3, color="k", ls=":", label="threshold")
    axes.set_xlabel("control iteration")
    axes.set_ylabel("error (mm)")
    kappa_axes = axes.twinx()
    kappa_axes.plot(iterations, [m["kappa"] for m in record.metrics], color="0.6", lw=0.8)
    kappa_axes.set_ylabel("target kappa", color="0.5")
    axes.set_title(_title(record))
    axes.legend(loc="upper right", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_joints(record: RunRecord, path: Path) -> None:
    """Per arm (one column each): the 7 measured joint positions within their limits (0 the
    lower limit, 1 the upper), and the tracking error, commanded minus measured (mrad)."""
    arms = record.arms or {}
    figure, axes = plt.subplots(2, len(arms), figsize=(6 * len(arms), 7), squeeze=False)
    for column, (name, arm) in enumerate(arms.items()):
        span = arm.position_upper - arm.position_lower
        fraction = (arm.position_measured - arm.position_lower) / span
        error = (arm.position_commanded - arm.position_measured) * 1e3
        top, bottom = axes[0, column], axes[1, column]
        for joint in range(7):
            top.plot(arm.times, fraction[:, joint], lw=1.0, label=f"joint {joint + 1}")
            bottom.plot(arm.times, error[:, joint], lw=0.8, label=f"joint {joint + 1}")
        for limit in (0.0, 1.0):
            top.axhline(limit, color="red", lw=1.0, ls="--")
        top.set_ylim(-0.05, 1.05)
        closest = np.nanmin(np.minimum(fraction, 1 - fraction)) if len(arm.times) else np.nan
        top.set_title(f"{name}: joint positions in their limits (margin >= {closest:.0%})")
        top.set_ylabel("(q - lower) / (upper - lower)")
        worst = np.nanmax(np.abs(error)) if len(arm.times) else np.nan
        bottom.set_title(f"{name}: commanded - measured (max |e| {worst:.2f} mrad)")
        bottom.set_ylabel("error (mrad)")
        bottom.set_xlabel("time (s)")
        top.legend(loc="best", fontsize=7, ncol=4)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def report_markdown(record: RunRecord) -> str:
    """A small markdown table of the run's outcome."""
    final = record.metrics[-1]
    rows = [
        ("outcome", record.summary.outcome if record.summary else "unknown"),
        ("iterations", final["iteration"]),
        ("shapes K", final["K"]),
        ("e_mean (mm)", f"{final['e_mean_m'] * 1e3:.2f}"),
        ("e_std (mm)", f"{final['e_std_m'] * 1e3:.2f}"),
        ("failed OCP solves", final["failed_solves"]),
        (
            "median OCP solve (ms)",
            f"{np.median([m['ocp_solve_time_s'] for m in record.metrics[1:]] or [0.0]) * 1e3:.3f}",
        ),
    ]
    if record.summary:
        rows.insert(4, ("threshold (mm)", f"{record.summary.threshold_m * 1e3:.2f}"))
        rows.append(("wall time of the loop (s)", f"{record.summary.wall_time_s:.3f}"))
    lines = ["| quantity | value |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(lines) + "\n"


def write_report(record: RunRecord, out: Path) -> list[Path]:
    """Write shapes.png, error.png, report.md and, for a run on arms, joints.png into `out`;
    returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "shapes.png", out / "error.png", out / "report.md"]
    plot_shapes(record, paths[0])
    plot_error(record, paths[1])
    paths[2].write_text(report_markdown(record))
    if record.arms:
        paths.append(out / "joints.png")
        plot_joints(record, paths[-1])
    return paths


def write_camera_overlay(log: Path, path: Path) -> bool:
    """Draw the log's last camera frame with its annotations into `path` (PNG); False if the
    log has no camera frames."""
    from dlo_drake.io.mcap_reader import last_camera_frame

    frame = last_camera_frame(log)
    if frame is None:
        return False
    draw_camera_overlay(frame, path)
    return True


def draw_camera_overlay(frame: AnnotatedFrame, path: Path) -> None:
    """Draw a camera frame with its annotations (the VFP's points, the true shape) into
    `path` (PNG), as Foxglove's image panel shows them."""
    import cv2

    image = frame.image_bgr.copy()
    for kind, rgba, points in frame.annotations:
        bgr = tuple(int(255 * c) for c in rgba[2::-1])
        pixels = np.round(points * 4).astype(np.int32)  # 2 bits of sub-pixel precision
        if kind == "POINTS":
            for centre in pixels:
                cv2.circle(image, tuple(centre), 12, bgr, 2, cv2.LINE_AA, shift=2)
        else:
            cv2.polylines(image, [pixels], False, bgr, 1, cv2.LINE_AA, shift=2)
    cv2.imwrite(str(path), image)


def _title(record: RunRecord) -> str:
    summary = record.summary
    scenario, method = (summary.scenario, summary.method) if summary else ("run", "?")
    final = record.metrics[-1]
    return (
        f"{scenario} ({method}): "
        f"e_mean {final['e_mean_m'] * 1e3:.2f} mm after {final['iteration']} iterations"
    )
