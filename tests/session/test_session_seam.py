"""The y-z path along and across its seam (session.png's path panel), against a closed form."""

import math

import numpy as np
import pytest

from teleweld.session import seam_coordinates

T = 0.004


@pytest.mark.parametrize("angle_deg", [90.0, 30.0, -150.0])
def test_a_weave_along_any_direction_becomes_travel_and_lateral(angle_deg):
    # a ±7.5 mm sine weave of period 1 s across a seam travelling 2 mm/s at angle_deg
    t = np.arange(round(20.0 / T)) * T
    d = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    n = np.array([-d[1], d[0]])
    lateral = 7.5 * np.sin(2 * math.pi * t)
    yz = np.array([40.0, -300.0]) + np.outer(2.0 * t, d) + np.outer(lateral, n)
    along, across, direction, origin = seam_coordinates(yz, T, window_s=1.0)
    np.testing.assert_allclose(direction, d, atol=1e-9)
    # the first second averages to its mid-travel point (1 mm along) with no lateral offset
    np.testing.assert_allclose(origin, yz[0] + 2.0 * (0.5 - T / 2) * d, atol=1e-9)
    np.testing.assert_allclose(across, lateral, atol=1e-9)
    np.testing.assert_allclose(along, 2.0 * t - 2.0 * (0.5 - T / 2), atol=1e-9)


def test_a_path_that_does_not_travel_is_not_rotated():
    yz = np.column_stack([np.sin(np.arange(500) * 0.1), np.zeros(500)])
    _, across, direction, _ = seam_coordinates(yz, T)
    assert list(direction) == [1.0, 0.0]
    np.testing.assert_allclose(across, 0.0, atol=1e-12)
