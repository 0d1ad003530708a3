"""Where the files the project ships are, and how to load the models (no network).

Two folders ship with the package: the models (`models/`, the Drake package `dlo_drake_models`)
and the scenario files (`diagrams/`). In a checkout or an editable install they are the
repository's top-level folders beside `dlo_drake/`; a wheel carries them as the data packages
`dlo_drake.shipped_models` and `dlo_drake.shipped_diagrams` (pyproject.toml maps the folders).
The environment variable DLO_DRAKE_MODELS names another models folder. A user who has Drake's
own `drake_models` package offline can register it too (see models/README.md).
"""

import os
from pathlib import Path

from pydrake.multibody.parsing import PackageMap, Parser

from dlo_drake.errors import UserError

_PACKAGE_DIR = Path(__file__).resolve().parent


def _shipped_folder(folder: str, data_package: str, marker: str) -> Path:
    """The repository's `folder` when this package sits in a checkout (it holds `marker`),
    else the installed data package's folder."""
    checkout = _PACKAGE_DIR.parent / folder
    if (checkout / marker).is_file():
        return checkout
    return _PACKAGE_DIR / data_package


MODELS_DIR = Path(
    os.environ.get("DLO_DRAKE_MODELS") or _shipped_folder("models", "shipped_models", "package.xml")
)
DIAGRAMS_DIR = _shipped_folder("diagrams", "shipped_diagrams", "mass_spring.yaml")


def make_parser(plant) -> Parser:
    """A Parser for `plant` whose package map knows `dlo_drake_models`."""
    parser = Parser(plant)
    add_model_packages(parser.package_map())
    return parser


def add_model_packages(package_map: PackageMap) -> None:
    """Register the project's models (package `dlo_drake_models`) in `package_map`."""
    package_xml = MODELS_DIR / "package.xml"
    if not package_map.Contains("dlo_drake_models"):
        package_map.AddPackageXml(str(package_xml))


def resolve(url: str, package_map: PackageMap) -> str:
    """A file path for a package:// URL or a plain path."""
    return package_map.ResolveUrl(url) if "://" in url else str(Path(url).resolve())


def shipped_scenario_files() -> list[Path]:
    """The scenario files that ship with the package, sorted by name."""
    return sorted(DIAGRAMS_DIR.glob("*.yaml"))


def resolve_scenario_file(argument: str | os.PathLike) -> Path:
    """The scenario file a command-line argument names.

    An existing path is itself. Otherwise a shipped file of that name: `iiwa_sim.yaml`,
    `iiwa_sim` and `diagrams/iiwa_sim.yaml` all name the shipped `iiwa_sim.yaml`, so the
    repository's examples work from any directory and from a wheel install.

    Raises:
        UserError: neither a file nor a shipped scenario file; the message lists those.
    """
    path = Path(argument)
    if path.is_file():
        return path
    if path.parent in (Path("."), Path("diagrams")):
        name = path.name if path.suffix == ".yaml" else f"{path.name}.yaml"
        shipped = DIAGRAMS_DIR / name
        if shipped.is_file():
            return shipped
    names = ", ".join(p.name for p in shipped_scenario_files())
    raise UserError(
        f"{argument}: no such scenario file, and no shipped scenario file of that name "
        f"(shipped: {names})"
    )
