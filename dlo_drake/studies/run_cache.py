"""Runs shared by the studies of one `reproduce` command: a run whose scenario (after its
override) and label equal one already made is not run again; its summary is reused with the
new run's study fields (`study`, `override`, params). table6's U1..M1 and concavity's OC1..OC4
are, for instance, isg-vs-linear's isg runs. The closed loop is deterministic for a scenario,
so a reused summary is the one the run would produce (its wall time is the first run's)."""

import typing

from dlo_drake.scenario import load_scenario
from dlo_drake.studies.pool import RunSpec, spec_fields


def run_key(spec: RunSpec) -> tuple[str, str]:
    """What makes two runs the same: the loaded scenario (every field, after the override)
    and the summary's scenario label."""
    scenario = load_scenario(spec.scenario_file, spec.name, spec.override)
    return repr(scenario), spec.label or spec.name


class RunCache:
    """The summaries of the runs made so far, by `run_key`; errors are not kept."""

    def __init__(self):
        self._done: dict[tuple[str, str], tuple[RunSpec, dict]] = {}

    def run(
        self, run: typing.Callable[[list[RunSpec]], list[dict]], specs: typing.Sequence[RunSpec]
    ) -> tuple[list[dict], int]:
        """The summaries of `specs` in their order, running through `run` only those not made
        before; and how many were reused."""
        keys = [run_key(spec) for spec in specs]
        todo = {}
        for key, spec in zip(keys, specs, strict=True):
            if key not in self._done and key not in todo:
                todo[key] = spec
        fresh = dict(zip(todo, run(list(todo.values())), strict=True))
        summaries = []
        for key, spec in zip(keys, specs, strict=True):
            if key in fresh and todo[key] is spec:
                summaries.append(fresh[key])
                continue
            source_spec, summary = self._done[key] if key in self._done else (todo[key], fresh[key])
            measured = {k: v for k, v in summary.items() if k not in spec_fields(source_spec)}
            summaries.append({**measured, **spec_fields(spec)})
        for key, summary in fresh.items():
            if summary.get("outcome") != "error":
                self._done[key] = (todo[key], summary)
        return summaries, len(specs) - len(fresh)
