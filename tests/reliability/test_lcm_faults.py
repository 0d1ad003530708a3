import pytest
from reliability.lcm_fault_cases import CASES, fake_station, lcm_url, problems, row, run_case


@pytest.fixture(scope="module")
def station_url(tmp_path_factory):
    with fake_station(lcm_url(), tmp_path_factory.mktemp("station") / "station.log") as url:
        yield url


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[case.name for case in CASES])
def test_lcm_fault(case, station_url, tmp_path):
    """The run rides through the transient fault or trips on the sustained one, as the case
    expects, with every command inside the joint and speed limits and the log and summary
    whole."""
    observation = run_case(case, station_url, tmp_path, CASES.index(case) + 1)
    assert problems(case, observation) == [], row(case, observation)
