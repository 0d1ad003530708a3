"""The project's errors: one base, and what each kind means for the command line.

Every error the project raises on purpose derives from `DloDrakeError`; the CLI catches only
these (and interruption), so anything else is a bug and shows its traceback (exit 1). The exit
status of each kind is in one table, `dlo_drake.exit_codes`.
"""


class DloDrakeError(Exception):
    """Something the project detected and reports in one line."""


class UserError(DloDrakeError):
    """A user mistake: a bad file, field, option or argument. The message names it and says
    what was expected."""


class LinkError(DloDrakeError):
    """A robot or the shape source went silent or spoke out of protocol; the arms hold
    position."""
