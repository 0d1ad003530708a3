"""Plots of a run: the shapes and the error curve."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from dlo_drake.metrics import point_errors  # noqa: E402


def plot_run(result, path: Path) -> None:
    """Write a PNG: left the shapes (settled initial, intermediary, desired, final), right the
    mean error to the desired shape per control iteration with the threshold.

    Args:
        result: a dlo_drake.simulation.RunResult.
        path: the PNG file to write.
    """
    summary = result.summary
    desired = np.asarray(summary["desired_points"])
    figure, (shapes_axes, error_axes) = plt.subplots(1, 2, figsize=(12, 5))
    for index, shape in enumerate(result.shapes[:-1]):
        shapes_axes.plot(
            *shape.T, color="0.8", lw=0.8, label="intermediary" if index == 0 else None
        )
    for key, style, label in (
        ("settled_initial_points", "o-", "initial (settled)"),
        ("desired_points", "s--", "desired"),
        ("final_points", ".-", "final"),
    ):
        shapes_axes.plot(*np.asarray(summary[key]).T, style, ms=4, label=label)
    shapes_axes.set_aspect("equal")
    shapes_axes.set_xlabel("x (m)")
    shapes_axes.set_ylabel("y (m)")
    shapes_axes.set_title(f"{summary['scenario']} ({summary['method']}, K={summary['num_shapes']})")
    shapes_axes.legend(loc="best", fontsize=8)

    errors = np.array([point_errors(points, desired).mean() for points in result.points])
    error_axes.semilogy(np.arange(len(errors)), errors * 1e3, label="e_mean to desired")
    error_axes.axhline(summary["threshold_m"] * 1e3, color="k", ls=":", label="threshold")
    error_axes.set_xlabel("control iteration")
    error_axes.set_ylabel("e_mean (mm)")
    verdict = "converged" if summary["converged"] else "not converged"
    error_axes.set_title(
        f"{verdict}: e_mean {summary['e_mean_m'] * 1e3:.2f} mm after {summary['iterations']} it."
    )
    error_axes.legend(loc="best", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
