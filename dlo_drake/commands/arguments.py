"""Argument handling shared by several commands: output folders, scenarios with --lcm-url, logs."""

from pathlib import Path

from dlo_drake.errors import UserError
from dlo_drake.models import resolve_scenario_file
from dlo_drake.scenario import IiwaLcm, Scenario, load_scenario


def make_dir(path: Path, option: str) -> Path:
    """Create the folder `path` given by `option` (and its parents).

    Raises:
        UserError: it cannot be created (naming the option).
    """
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"{option} {path}: cannot create the directory: {error}") from None
    return path


def lcm_scenario(args) -> Scenario:
    """The scenario of `args.file` (a path, or a shipped file's name), `args.scenario`,
    `args.override`, with `--lcm-url` applied.

    Raises:
        UserError: --lcm-url given for a scenario whose plant is not `!IiwaLcm`.
    """
    args.file = resolve_scenario_file(args.file)
    scenario = load_scenario(args.file, args.scenario, args.override)
    if args.lcm_url is not None:
        if not isinstance(scenario.plant, IiwaLcm):
            raise UserError("--lcm-url needs a scenario with plant: !IiwaLcm {...}")
        scenario.plant_lcm_bus().lcm_url = args.lcm_url
    return scenario


def read_log(path: Path):
    """The RunRecord of the MCAP log `path`.

    Raises:
        UserError: no such file, not a readable dlo-drake log, or a log without samples.
    """
    from dlo_drake.io.mcap_log import read_run

    if not path.is_file():
        raise UserError(f"{path}: no such log file")
    try:
        record = read_run(path)
    except Exception as error:
        raise UserError(f"{path}: not a readable dlo-drake MCAP log: {error}") from None
    if len(record.times) == 0:
        raise UserError(f"{path}: the log holds no samples")
    return record
