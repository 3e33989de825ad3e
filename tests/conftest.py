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
def opensim_arm(tmp_path_factory):
    """OpenSim's arm26 (activation floors raised to 0.01, as OpenSim 4.6 requires) and an
    initialized state: the reference of the OpenSim comparisons."""
    import opensim as osim

    from test_muscle_opensim import ARM26, _fixed_copy

    assert ARM26.exists(), f"OpenSim test data missing: {ARM26}"
    osim.Logger.setLevelString("error")
    model = osim.Model(str(_fixed_copy(tmp_path_factory.mktemp("arm26"))))
    state = model.initSystem()
    return model, state


@pytest.fixture(scope="module")
def ours():
    """nseca's arm26 muscles with the same activation floors as :func:`opensim_arm`."""
    import warnings

    from nseca.muscle import load_osim
    from test_muscle_opensim import ARM26

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        muscles = load_osim(ARM26)
    return {name: m.__class__(m.params.replace(minimum_activation=0.01, min_control=0.01))
            for name, m in muscles.items()}


@pytest.fixture(scope="module")
def data_dir() -> Path:
    """The OpenSim data folder (``tests/data/opensim``, part of the repository).

    Its absence is a failure with a clear message, not a skip: the data ships with the tests.
    """
    assert OPENSIM_DATA.is_dir(), (f"OpenSim test data missing: {OPENSIM_DATA} (it is part of "
                                   "the repository; see tests/data/opensim/NOTICE.md)")
    return OPENSIM_DATA
