"""The shape-latency study: its runs load with the loop reading late, noisy shapes, and a late
shape is what the loop really reads."""

import pytest

from dlo_drake.scenario import ScenarioError, load_scenario
from dlo_drake.simulation import run
from dlo_drake.studies import shape_latency
from dlo_drake.studies.base import DEFAULT_SCENARIO_FILE
from dlo_drake.studies.studies import build_study


def test_every_scenario_runs_at_every_latency_and_noise_with_both_controllers():
    study = build_study("shape-latency")
    grid = {
        (r.name, r.params["controller"], r.params["latency_s"], r.params["noise_m"])
        for r in study.runs
    }
    assert (
        len(study.runs)
        == len(grid)
        == 4 * 2 * len(shape_latency.LATENCIES_S) * len(shape_latency.NOISES_M)
    )
    run_spec = next(
        r
        for r in study.runs
        if r.params["controller"] == "paper" and r.params["latency_s"] == 1.5
        and r.params["noise_m"] > 0
    )  # fmt: skip
    scenario = load_scenario(run_spec.scenario_file, run_spec.name, run_spec.override)
    assert scenario.controller.broyden_rate == 0.0
    assert scenario.shape_source.latency == 1.5 and scenario.shape_source.noise == 0.0015


def test_a_late_shape_changes_the_run_and_an_ideal_one_does_not():
    """Latency 0 and noise 0 is the plain ground truth (the same run exactly); a latency of a
    control period makes the loop see the step before, and the run differs."""
    plain = run(load_scenario(DEFAULT_SCENARIO_FILE, "S1"), name="S1").summary
    ideal = run(
        load_scenario(DEFAULT_SCENARIO_FILE, "S1", "{shape_source: !GroundTruth {latency: 0}}"),
        name="S1",
    ).summary
    late = run(
        load_scenario(DEFAULT_SCENARIO_FILE, "S1", "{shape_source: !GroundTruth {latency: 1}}"),
        name="S1",
    ).summary
    assert (ideal.iterations, ideal.e_mean_m) == (plain.iterations, plain.e_mean_m)
    assert plain.converged and late.iterations != plain.iterations


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("{shape_source: !GroundTruth {latency: -0.5}}", "shape_source.latency: expected"),
        ("{shape_source: !GroundTruth {noise: .nan}}", "shape_source.noise: expected"),
        ("{shape_source: !GroundTruth {seed: -1}}", "shape_source.seed: expected an integer"),
        (
            "{plant: !IiwaLcm {}, shape_source: !GroundTruth {noise: 0.001}}",
            "shape_source: expected !GroundTruth {} with plant !IiwaLcm",
        ),
    ],
)
def test_bad_sensor_settings_name_their_field(override, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario(DEFAULT_SCENARIO_FILE, "U1", override)
