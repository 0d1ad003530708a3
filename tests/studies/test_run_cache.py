"""RunCache: a run already made by an earlier study of the same command is reused, with the new
study's fields; a different scenario is run."""

from pathlib import Path

from dlo_drake.studies.pool import RunSpec
from dlo_drake.studies.run_cache import RunCache, run_key

MASS_SPRING = str(Path(__file__).resolve().parents[2] / "diagrams" / "mass_spring.yaml")
PAPER = '{"controller": {"broyden_rate": 0.0}}'
PAPER_ISG = '{"controller": {"broyden_rate": 0.0}, "isg": {"method": "isg"}}'
PAPER_NONE = '{"controller": {"broyden_rate": 0.0}, "isg": {"method": "none"}}'


def _spec(override, study, **params):
    return RunSpec(MASS_SPRING, "U1", override, study, {"run_id": f"{study}/U1", **params})


def test_equivalent_overrides_are_the_same_run():
    """The key is the loaded scenario: `isg.method: isg` is the default, so it adds nothing."""
    assert run_key(_spec(PAPER, "a")) == run_key(_spec(PAPER_ISG, "b"))
    assert run_key(_spec(PAPER, "a")) != run_key(_spec(PAPER_NONE, "b"))
    assert run_key(_spec(PAPER, "a")) != run_key(_spec(None, "a"))


def test_cache_runs_only_new_scenarios_and_relabels_the_reused():
    made = []

    def run(specs):
        made.append([spec.params["run_id"] for spec in specs])
        return [
            {"scenario": s.name, "e_mean_m": 0.004, "study": s.study, "override": s.override}
            | s.params
            for s in specs
        ]

    cache = RunCache()
    first, reused = cache.run(run, [_spec(PAPER, "table6", controller="paper", initial=1)])
    assert reused == 0 and made == [["table6/U1"]]
    specs = [
        _spec(PAPER_ISG, "isg-vs-linear", controller="paper", planner="isg"),
        _spec(PAPER_NONE, "isg-vs-linear", controller="paper", planner="none"),
    ]
    second, reused = cache.run(run, specs)
    assert reused == 1 and made[-1] == ["isg-vs-linear/U1"]
    again = second[0]
    assert again["study"] == "isg-vs-linear" and again["override"] == PAPER_ISG
    assert again["planner"] == "isg" and "initial" not in again
    assert again["e_mean_m"] == first[0]["e_mean_m"]
    assert second[1]["planner"] == "none"


def test_errors_are_not_reused():
    """A run that ended in an error is run again by the next study."""
    made = []

    def run(specs):
        made.append(len(specs))
        return [{"scenario": s.name, "outcome": "error"} for s in specs]

    cache = RunCache()
    cache.run(run, [_spec(PAPER, "a")])
    cache.run(run, [_spec(PAPER_ISG, "b")])
    assert made == [1, 1]
