"""The one table from errors and outcomes to the `dlo-drake` exit status.

0    the run completed, converged or not (converged, budget_exhausted,
     measured_converged, plant_failed)
1    a bug: an exception that is not a `DloDrakeError` (its traceback is shown)
2    a user mistake (`UserError`: the message names the file, field or option)
3    a robot or the shape source went silent (`LinkError`, outcomes fault and
     shape_source_failed): the arms hold position
130  interrupted (Ctrl-C or SIGTERM), after the summary and the log were written
"""

from dlo_drake.errors import DloDrakeError, LinkError, UserError
from dlo_drake.outcome import Outcome

INTERRUPTED = 130

_ERRORS: tuple[tuple[type[DloDrakeError], int], ...] = (
    (UserError, 2),
    (LinkError, 3),
    (DloDrakeError, 1),
)

_OUTCOMES: dict[Outcome, int] = {
    Outcome.CONVERGED: 0,
    Outcome.BUDGET_EXHAUSTED: 0,
    Outcome.MEASURED_CONVERGED: 0,
    Outcome.PLANT_FAILED: 0,
    Outcome.FAULT: 3,
    Outcome.SHAPE_SOURCE_FAILED: 3,
    Outcome.INTERRUPTED: INTERRUPTED,
}


def error_exit_status(error: DloDrakeError) -> int:
    """The exit status of a reported error: that of the first table entry it is an instance
    of (the most specific kinds come first)."""
    return next(status for kind, status in _ERRORS if isinstance(error, kind))


def outcome_exit_status(outcome: Outcome) -> int:
    """The exit status of a run that ended with `outcome`."""
    return _OUTCOMES[Outcome(outcome)]
