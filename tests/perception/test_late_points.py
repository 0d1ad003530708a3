"""LatePoints: the true points `latency` s old, plus seeded Gaussian noise."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from dlo_drake.perception.late_points import SAMPLE_PERIOD_S, LatePoints


class Clock(LeafSystem):
    """[t, 2 t + 1] (a point that moves with time), and [5, 5] before t = 0."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort(
            "points",
            2,
            lambda context, output: output.SetFromVector(
                [context.get_time(), 2.0 * context.get_time() + 1.0]
            ),
        )


class Reader(LeafSystem):
    """Records its input at its own periodic event, every `period` s: what a controller sees."""

    def __init__(self, period: float):
        super().__init__()
        self.input = self.DeclareVectorInputPort("points", 2)
        self.seen, self.times = [], []
        self.DeclarePeriodicPublishEvent(period, 0.0, self._read)

        self.time = self.DeclareVectorInputPort("shape_time", 1)

    def _read(self, context):
        self.seen.append((context.get_time(), self.input.Eval(context).copy()))
        self.times.append(self.time.Eval(context)[0])


def run(latency: float, noise: float = 0.0, seed: int = 0, period: float = 0.25, until=3.0):
    builder = DiagramBuilder()
    clock = builder.AddSystem(Clock())
    late = builder.AddSystem(LatePoints(2, latency, noise, seed))
    reader = builder.AddSystem(Reader(period))
    builder.Connect(clock.get_output_port(), late.GetInputPort("true_points"))
    builder.Connect(late.GetOutputPort("dlo_points"), reader.input)
    builder.Connect(late.GetOutputPort("shape_time"), reader.time)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(until)
    run.shape_times = reader.times
    return late, reader.seen


@pytest.mark.parametrize("latency", [0.5, 0.25, 0.013, 1.0])
def test_a_reader_sees_the_points_exactly_latency_old(latency):
    late, seen = run(latency)
    assert latency / late.sample_period == pytest.approx(round(latency / late.sample_period))
    assert late.sample_period <= SAMPLE_PERIOD_S + 1e-12
    period = late.sample_period
    # shape_time is when the points were sampled: the clock's x.
    np.testing.assert_allclose(run.shape_times, [p[0] for _, p in seen], atol=1e-9)
    for t, points in seen:
        np.testing.assert_allclose(points[1], 2.0 * points[0] + 1.0, atol=1e-9)
        sampled = points[0]  # When the points the reader sees were sampled, s.
        if t < latency:
            assert sampled == pytest.approx(0.0, abs=1e-9)  # The initial points.
        elif abs(t / period - round(t / period)) < 1e-6:  # At a sample instant: exact.
            assert sampled == pytest.approx(t - latency, abs=1e-9), f"t={t}"
        else:  # Between samples: up to one sample period younger.
            assert t - latency - 1e-9 <= sampled <= t - latency + period + 1e-9, f"t={t}"


def test_without_latency_or_noise_the_points_pass_through():
    _, seen = run(0.0)
    for t, points in seen:
        np.testing.assert_allclose(points, [t, 2.0 * t + 1.0], atol=1e-12)


@pytest.mark.parametrize("latency", [0.0, 0.1])
def test_the_noise_has_the_given_deviation_and_repeats_with_its_seed(latency):
    noise = 0.002
    _, seen = run(latency, noise, seed=3, period=0.01, until=20.0)
    errors = np.array([p - [max(t - latency, 0), 2 * max(t - latency, 0) + 1] for t, p in seen])
    assert abs(errors.mean()) < 4 * noise / np.sqrt(errors.size)
    assert errors.std() == pytest.approx(noise, rel=0.05)
    _, again = run(latency, noise, seed=3, period=0.01, until=20.0)
    np.testing.assert_array_equal([p for _, p in again], [p for _, p in seen])
    _, other = run(latency, noise, seed=4, period=0.01, until=20.0)
    assert not np.allclose([p for _, p in other], [p for _, p in seen])


def test_bad_settings_are_rejected():
    with pytest.raises(ValueError, match="latency -1"):
        LatePoints(2, -1.0, 0.0)
