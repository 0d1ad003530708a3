"""Where the project's models are and how to load them (no network).

`package://dlo_drake_models/...` resolves to the repository's `models/` folder (or the folder
named by the environment variable DLO_DRAKE_MODELS). A user who has Drake's own
`drake_models` package offline can register it too (see models/README.md).
"""

import os
from pathlib import Path

from pydrake.multibody.parsing import PackageMap, Parser

MODELS_DIR = Path(os.environ.get("DLO_DRAKE_MODELS", Path(__file__).parents[1] / "models"))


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
