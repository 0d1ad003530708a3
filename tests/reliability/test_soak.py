"""Soak: the mass-spring closed loop through a cycle of desired shapes keeps its memory flat
and its log whole (tests/reliability/soak.py). The short soak is part of `make test`; the
100,000-iteration one runs with `make soak` (marker `soak`)."""

import sys

import pytest
from reliability.soak import problems, run_soak, soak_row


def test_a_short_soak_keeps_memory_flat_and_the_log_whole(tmp_path):
    """3,000 iterations (about 17 targets): VmRSS grows less than 2 MiB + 20 B an iteration
    after a 500-iteration warm-up, the VectorLogSinks hold one target's ticks at most, every
    target is reached, and the log holds every tick, counted, and the summary."""
    result = run_soak(3000, tmp_path / "soak.mcap", warmup_iterations=500, sample_every=500)
    assert problems(result) == []
    assert result.targets_finished >= 10
    assert result.log.summary["targets_reached"] == result.targets_reached
    assert result.log.summary["iterations"] == 3000


def test_sinks_kept_across_targets_are_reported(tmp_path):
    """Without clearing, the VectorLogSinks keep every earlier target's ticks, and the soak's
    verdict says so."""
    result = run_soak(
        1000, tmp_path / "soak.mcap", warmup_iterations=300, sample_every=350, clear_sinks=False
    )
    assert result.max_stale_sink_samples > 300
    assert any("VectorLogSinks held" in problem for problem in problems(result))


@pytest.mark.soak
def test_soak_100000_iterations(tmp_path):
    """100,000 iterations: the table row passes (flat memory, every target reached, the log
    complete); the figures are printed."""
    row = soak_row(100_000, tmp_path, progress=lambda line: print(line, file=sys.stderr))
    print("\n" + " | ".join(str(row[key]) for key in ("observed", "figures")))
    assert row["passed"], row["observed"]
