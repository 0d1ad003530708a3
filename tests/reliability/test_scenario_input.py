import contextlib
import io

import pytest
from reliability.scenario_input_cases import BASE, CASES

from dlo_drake.cli import main


def run_case(case, tmp_path) -> tuple[int, str]:
    """Run `dlo-drake run` in-process on the case; returns (exit code, stderr)."""
    path = tmp_path / "s.yaml"
    path.write_text(case.file_text if case.file_text is not None else BASE)
    argv = [
        "run",
        str(path),
        "--scenario",
        case.scenario,
        "--out",
        str(tmp_path / "out"),
        "--quiet",
    ]
    if case.override is not None:
        argv += ["--override", case.override]
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        code = main(argv)
    return code, stderr.getvalue()


@pytest.mark.parametrize("case", CASES, ids=[case.name for case in CASES])
def test_malformed_input_exits_2_with_one_clear_line(case, tmp_path):
    """A malformed scenario or override exits 2 with one line naming what is wrong, and runs
    nothing."""
    code, stderr = run_case(case, tmp_path)
    lines = [line for line in stderr.splitlines() if not line.startswith("INFO:")]
    assert code == 2, stderr
    assert len(lines) == 1 and case.expected in lines[0], stderr
    assert "Traceback" not in stderr
    assert not (tmp_path / "out" / "run.mcap").exists()
