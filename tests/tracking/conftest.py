import pytest

pytest.importorskip("cv2")

from teleweld.motion import OperatorModel, standard_pattern, synthesize_weld


@pytest.fixture(scope="session")
def weld():
    """20 s of the synthetic welder's Christmas tree (250 Hz)."""
    return synthesize_weld(standard_pattern("christmas-tree"), OperatorModel(), 20.0, seed=3)


@pytest.fixture(scope="session")
def hand_50hz(weld):
    """The hand at 50 Hz frame times: (t, poses)."""
    return weld.t[::5], weld.poses[::5]
