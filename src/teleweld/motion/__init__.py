"""The synthetic welder: weave patterns, a human operator and a camera, with ground truth.

A :class:`WeavePattern` is the exactly periodic motion a welder intends in the y-z plane
(straight line, zigzag, Christmas tree, crescent, circular loops). :func:`synthesize_weld`
performs it as an :class:`OperatorModel` hand would: slow drift of period, width, direction
and speed, slow wander of x and the angles, physiological tremor (8-12 Hz) and wobble
(1-3.5 Hz). :func:`camera_frames` films that hand at 50 Hz with timing jitter, measurement
noise and dropped frames. Every signal keeps its ground truth beside the observed one.

Units are mm, s and deg; a pose is (x, y, z, a, b, c). The travel direction is measured in
degrees from +z towards +y (0: travel along +z, weave along y).

Examples
--------
>>> from teleweld.motion import OperatorModel, standard_pattern, synthesize_weld
>>> weld = synthesize_weld(standard_pattern("christmas-tree"), OperatorModel(), 30.0, seed=1)
>>> weld.poses.shape, weld.truth.shape
((7501, 6), (7501, 6))
"""

from teleweld.motion._camera import CameraFrames, CameraModel, camera_frames
from teleweld.motion._noise import band_limited_noise
from teleweld.motion._operator import OperatorModel, SyntheticWeld, synthesize_weld
from teleweld.motion._pattern import (
    PATTERNS,
    PatternKind,
    WeavePattern,
    standard_pattern,
    travel_axis,
    weave_axis,
)

__all__ = [
    "PATTERNS",
    "CameraFrames",
    "CameraModel",
    "OperatorModel",
    "PatternKind",
    "SyntheticWeld",
    "WeavePattern",
    "band_limited_noise",
    "camera_frames",
    "standard_pattern",
    "synthesize_weld",
    "travel_axis",
    "weave_axis",
]
