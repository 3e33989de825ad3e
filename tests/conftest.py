"""Fixtures shared by the test modules."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared_data import OPENSIM_DATA


@pytest.fixture(scope="module")
def opensim_quiet():
    """No opensim.log in the working directory and no OpenSim chatter in the test log."""
    import opensim as osim

    osim.Logger.removeFileSink()
    old = osim.Logger.getLevel()
    osim.Logger.setLevel(osim.Logger.Level_Off)
    yield
    osim.Logger.setLevel(old)


@pytest.fixture(scope="module")
def data_dir() -> Path:
    """The OpenSim data folder (``tests/data/opensim``, part of the repository).

    Its absence is a failure with a clear message, not a skip: the data ships with the tests.
    """
    assert OPENSIM_DATA.is_dir(), (f"OpenSim test data missing: {OPENSIM_DATA} (it is part of "
                                   "the repository; see tests/data/opensim/NOTICE.md)")
    return OPENSIM_DATA
