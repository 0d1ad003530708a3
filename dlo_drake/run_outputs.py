"""Everything a finished run writes, from its in-memory result: the log's closing records,
summary.json and the figures."""

from pathlib import Path

from dlo_drake.io.mcap_log import McapLogger
from dlo_drake.outcome import Outcome
from dlo_drake.summarize import RunResult

LOG_NAME = "run.mcap"  # The run's MCAP log in its output directory.
SUMMARY_NAME = "summary.json"

# Outcomes after which no figures are drawn: nothing ran (the shape source never gave a
# shape), or the arms hold after a fault and the process should stop at once (the figures can
# be made from the log later with `dlo-drake report`).
_NO_FIGURES = (Outcome.FAULT, Outcome.SHAPE_SOURCE_FAILED)


def write_run_outputs(
    result: RunResult,
    *,
    logger: McapLogger | None = None,
    context=None,
    out_dir: Path | None = None,
) -> list[Path]:
    """Write a run's outputs: the log's final state and summary (when it has a log), then in
    `out_dir` summary.json, shapes.png, error.png, report.md and camera.png (with a camera).

    Args:
        result: the finished run.
        logger: the run's MCAP logger, still open (closed by the caller).
        context: the simulator's root context at the end (for the log's final state).
        out_dir: the output directory, or None for the log alone.

    Returns:
        The files written in `out_dir`.
    """
    summary = result.summary
    if logger is not None:
        if summary.outcome != Outcome.SHAPE_SOURCE_FAILED:  # Else there is no state to log.
            logger.write_final(context)
        logger.write_summary(summary.to_dict())
    if out_dir is None:
        return []
    from dlo_drake.io.report import draw_camera_overlay, write_report

    summary.save(out_dir / SUMMARY_NAME)
    written = [out_dir / SUMMARY_NAME]
    if summary.outcome in _NO_FIGURES:
        return written
    written += write_report(result.record, out_dir)
    frame = logger.last_camera_frame if logger is not None else None
    if frame is not None:
        draw_camera_overlay(frame, out_dir / "camera.png")
        written.append(out_dir / "camera.png")
    return written
