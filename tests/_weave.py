"""Poses of a weave for the extrapolation tests: y lateral, z along the travel."""

from __future__ import annotations

import numpy as np


def weave_poses(y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Poses (N, 6): x 20 mm from the plane, the given y and z, a fixed torch orientation."""
    poses = np.zeros((len(y), 6))
    poses[:, 0] = 20.0
    poses[:, 1] = y
    poses[:, 2] = z
    poses[:, 3:] = (1.0, 15.0, -3.0)
    return poses
