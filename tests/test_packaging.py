"""Packaging: the wheel carries the package, the models and the scenario files, and an install
from it runs a mass-spring and an arms scenario from a directory outside the repository."""

import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from dlo_drake import models
from dlo_drake.errors import UserError

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]


def _tree_packages() -> set[str]:
    """Every package the wheel must hold: dlo_drake's subpackages and each mapped data folder
    with its subfolders."""
    packages = {
        ".".join(init.parent.relative_to(REPO).parts)
        for init in (REPO / "dlo_drake").rglob("__init__.py")
    }
    for package, folder in PYPROJECT["package-dir"].items():
        for directory in [REPO / folder, *(REPO / folder).rglob("*")]:
            if directory.is_dir() and directory.name != "__pycache__":
                packages.add(".".join([package, *directory.relative_to(REPO / folder).parts]))
    return packages


def _shipped_files() -> dict[str, Path]:
    """{path inside the wheel: source file} of every file in the mapped data folders."""
    files = {}
    for package, folder in PYPROJECT["package-dir"].items():
        for path in sorted((REPO / folder).rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                inside = "/".join([*package.split("."), *path.relative_to(REPO / folder).parts])
                files[inside] = path
    return files


def test_pyproject_lists_every_package_of_the_tree():
    """pyproject.toml's explicit package list is exactly the tree's packages and data folders."""
    assert set(PYPROJECT["packages"]) == _tree_packages()


def test_checkout_uses_the_repository_folders():
    """In a checkout the models and scenario files are the repository's own folders."""
    assert models.MODELS_DIR == REPO / "models"
    assert models.DIAGRAMS_DIR == REPO / "diagrams"
    assert models.shipped_scenario_files() == sorted((REPO / "diagrams").glob("*.yaml"))


@pytest.mark.parametrize("argument", ["iiwa_sim.yaml", "iiwa_sim", "diagrams/iiwa_sim.yaml"])
def test_scenario_argument_names_a_shipped_file_from_anywhere(argument, tmp_path, monkeypatch):
    """From a directory without such a file, a name (with or without .yaml, or under
    diagrams/) resolves to the shipped file."""
    monkeypatch.chdir(tmp_path)
    assert models.resolve_scenario_file(argument) == REPO / "diagrams" / "iiwa_sim.yaml"


def test_an_existing_path_wins_over_a_shipped_name(tmp_path, monkeypatch):
    """A file that exists is used as given, even when a shipped file has its name."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "iiwa_sim.yaml").write_text("U1: {}\n")
    assert models.resolve_scenario_file("iiwa_sim.yaml") == Path("iiwa_sim.yaml")


@pytest.mark.parametrize("argument", ["nothing.yaml", "elsewhere/iiwa_sim.yaml"])
def test_unknown_scenario_file_is_a_user_error(argument, tmp_path, monkeypatch):
    """Neither a file nor a shipped name (a path in another folder is not a name): one line
    naming the argument and listing the shipped files."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError, match=rf"^{argument}: no such scenario file.*iiwa_sim\.yaml"):
        models.resolve_scenario_file(argument)


def _fresh_environment() -> dict[str, str]:
    """The environment minus what would let the repository or the shared venv leak in."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.pop("DLO_DRAKE_MODELS", None)
    env["MPLBACKEND"] = "Agg"
    return env


def _check(command: list, cwd: Path, env: dict, timeout: float) -> str:
    result = subprocess.run(
        command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert result.returncode == 0, f"{command}\n{result.stdout}\n{result.stderr}"
    return result.stdout


@pytest.mark.slow
def test_wheel_installs_into_a_fresh_venv_and_runs_outside_the_repository(tmp_path):
    """The wheel holds every model and scenario file; pip installs it (with its dependencies)
    into a new venv, and from a directory outside the repository `dlo-drake run` completes a
    mass-spring scenario and a short two-arm scenario from the installed scenario files."""
    source = tmp_path / "source"  # a copy, so that building leaves no build/ in the repository
    source.mkdir()
    for name in ("pyproject.toml", "README.md", "dlo_drake", "models", "diagrams"):
        if (REPO / name).is_dir():
            ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
            shutil.copytree(REPO / name, source / name, ignore=ignore)
        else:
            shutil.copy2(REPO / name, source / name)
    env = _fresh_environment()
    wheels = tmp_path / "wheels"
    pip_wheel = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", wheels, source]
    _check(pip_wheel, tmp_path, env, 600)
    (wheel,) = wheels.glob("dlo_drake-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    missing = sorted(inside for inside in _shipped_files() if inside not in names)
    assert not missing, f"not in the wheel: {missing}"

    venv = tmp_path / "fresh"
    _check([sys.executable, "-m", "venv", venv], tmp_path, env, 300)
    python, dlo_drake = venv / "bin" / "python", venv / "bin" / "dlo-drake"
    _check([python, "-m", "pip", "install", "-q", wheel], tmp_path, env, 1200)

    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _check(
        [python, "-c", "import dlo_drake, sys; print(dlo_drake.__file__); print(sys.path)"],
        work,
        env,
        60,
    )
    assert str(venv) in where.splitlines()[0] and str(REPO) not in where

    def shipped(name: str) -> str:
        code = f"from dlo_drake.models import resolve_scenario_file as r; print(r({name!r}))"
        path = _check([python, "-c", code], work, env, 60).strip()
        assert path.startswith(str(venv)), path
        return path

    out = _check(
        [dlo_drake, "run", shipped("mass_spring.yaml"), "--scenario", "U1", "--out", "ms"],
        work,
        env,
        600,
    )
    assert out.startswith("U1: converged"), out
    # Arms: two simulated iiwa, budget 1 x K iterations (the run still ends by itself).
    override = "{controller: {budget_per_shape: 1}}"
    arms = [dlo_drake, "run", shipped("iiwa_sim.yaml"), "--scenario", "U1"]
    out = _check([*arms, "--override", override, "--out", "arms"], work, env, 900)
    assert out.startswith("U1: "), out
    assert (work / "arms" / "summary.json").is_file() and (work / "arms" / "run.mcap").is_file()
