import pytest

from dlo_drake.studies.studies import STUDY_NAMES, build_study


@pytest.fixture(scope="session")
def studies():
    """Every study's run list, built once for the session."""
    return {name: build_study(name) for name in STUDY_NAMES}
