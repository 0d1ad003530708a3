"""The project's errors: one base, and what each kind means for the command line.

Every error the project raises on purpose derives from `DloDrakeError`; the CLI catches only
these (and interruption), so anything else is a bug and shows its traceback (exit 1). The exit
status of each kind is its class attribute `exit_code`, read by `dlo_drake.cli`.
"""


class DloDrakeError(Exception):
    """Something the project detected and reports in one line; exit status 1 unless a
    subclass says otherwise."""

    exit_code = 1


class UserError(DloDrakeError):
    """A user mistake: a bad file, field, option or argument. The message names it and says
    what was expected; the CLI exits 2."""

    exit_code = 2


class LinkError(DloDrakeError):
    """A robot or the shape source went silent or spoke out of protocol; the arms hold
    position and the CLI exits 3."""

    exit_code = 3
