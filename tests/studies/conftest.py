import pytest

from dlo_drake.studies.studies import ALL_STUDIES, build_study


@pytest.fixture(scope="session")
def studies():
    """Every study of `--study all`: its run list, built once for the session."""
    return {name: build_study(name) for name in ALL_STUDIES}
