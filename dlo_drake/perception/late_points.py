"""The true DLO points as a shape sensor with a latency and an error would report them
(`shape_source: !GroundTruth {latency: ..., noise: ...}`, docs/method.md section 9.5): to rehearse,
on a simulated plant, what a real camera's delay and measurement error do to the loop."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

# The sensor samples the true points at least this often, s; the latency is a whole number of
# samples (of latency / ceil(latency / SAMPLE_PERIOD_S) s each).
SAMPLE_PERIOD_S = 0.01


class LatePoints(LeafSystem):
    """``dlo_points`` as the true points were `latency` s ago, plus Gaussian noise.

    .. pydrake_system::

        name: LatePoints
        input_ports:
        - true_points
        output_ports:
        - dlo_points
        - shape_time

    Every sample period p (`SAMPLE_PERIOD_S` or less, `latency` = k p) the true points (2N, m)
    enter a queue k samples long, started full of the initial points; the output is the
    queue's oldest sample plus independent Gaussian noise of standard deviation `noise` (m) on
    each coordinate, drawn from `seed` and the sample's index (the same run gives the same
    noise). A system whose periodic event falls at the same instant as a sample reads the
    points exactly `latency` s old; between samples they are up to p younger. With `latency`
    = 0 the output is the input (plus noise, drawn afresh every `SAMPLE_PERIOD_S`).
    ``shape_time`` (1,) is when the output's points were sampled, s (the time now without
    latency).

    Args:
        size: 2N.
        latency: s, >= 0.
        noise: m, >= 0.
        seed: the noise's seed, an integer >= 0.
    """

    def __init__(self, size: int, latency: float, noise: float, seed: int = 0):
        super().__init__()
        if not (latency >= 0 and noise >= 0 and seed >= 0):
            raise ValueError(f"LatePoints: latency {latency}, noise {noise}, seed {seed}")
        self._size, self._noise, self._seed = size, noise, seed
        self._steps = math.ceil(latency / SAMPLE_PERIOD_S - 1e-9) if latency > 0 else 0
        self._period = latency / self._steps if self._steps else SAMPLE_PERIOD_S
        self._input = self.DeclareVectorInputPort("true_points", size)
        if self._steps:
            # [index of the latest sample, the k sample times, the k samples], oldest first;
            # index -1 until the initialization fills the queue (systems initialized at the
            # same instant, such as a planner making its plan, read the input itself).
            self._queue = self.DeclareDiscreteState(
                np.concatenate([[-1.0], np.zeros(self._steps * (1 + size))])
            )
            self.DeclareInitializationDiscreteUpdateEvent(self._fill)
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._push)
        prerequisites = {self.all_sources_ticket()}
        self.DeclareVectorOutputPort(
            "dlo_points", size, self._output, prerequisites_of_calc=prerequisites
        )
        self.DeclareVectorOutputPort(
            "shape_time", 1, self._shape_time, prerequisites_of_calc=prerequisites
        )

    @property
    def sample_period(self) -> float:
        """p, s."""
        return self._period

    def _fill(self, context, discrete_state):
        points, k = self._input.Eval(context), self._steps
        discrete_state.get_mutable_vector(self._queue).SetFromVector(
            np.concatenate([[0.0], np.full(k, context.get_time()), np.tile(points, k)])
        )

    def _push(self, context, discrete_state):
        state, k = context.get_discrete_state(self._queue).get_value(), self._steps
        index, times, samples = state[0], state[1 : 1 + k], state[1 + k :]
        discrete_state.get_mutable_vector(self._queue).SetFromVector(
            np.concatenate(
                [
                    [index + 1.0],
                    times[1:],
                    [context.get_time()],
                    samples[self._size :],
                    self._input.Eval(context),
                ]
            )
        )

    def _output(self, context, output: BasicVector):
        if self._steps:
            state = context.get_discrete_state(self._queue).get_value()
            first = 1 + self._steps
            index, points = int(state[0]), state[first : first + self._size]
            if index < 0:
                points = self._input.Eval(context)
        else:
            index, points = round(context.get_time() / self._period), self._input.Eval(context)
        if self._noise > 0:
            rng = np.random.default_rng([self._seed, max(index, 0)])
            points = points + self._noise * rng.standard_normal(self._size)
        output.SetFromVector(points)

    def _shape_time(self, context, output: BasicVector):
        state = context.get_discrete_state(self._queue).get_value() if self._steps else None
        if state is None or state[0] < 0:
            output.SetFromVector([context.get_time()])
        else:
            output.SetFromVector([state[1]])
