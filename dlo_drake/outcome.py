"""How a closed-loop run ended: the `outcome` field of its summary."""

import enum


class Outcome(enum.StrEnum):
    """A run's outcome. A `StrEnum`, so it is written to JSON as its plain value and compares
    equal to it (`Outcome.CONVERGED == "converged"`)."""

    CONVERGED = "converged"  # The true shape's e_mean fell below the threshold.
    BUDGET_EXHAUSTED = "budget_exhausted"  # The iteration budget ran out above the threshold.
    # The shape source (a camera) reached the threshold; the true shape did not.
    MEASURED_CONVERGED = "measured_converged"
    PLANT_FAILED = "plant_failed"  # The plant could not go on (no equilibrium, a blow-up).
    FAULT = "fault"  # A robot link went silent or out of protocol: the arms hold position.
    SHAPE_SOURCE_FAILED = "shape_source_failed"  # The shape source never gave a shape.
    INTERRUPTED = "interrupted"  # Ctrl-C or SIGTERM; the summary holds the state reached.
