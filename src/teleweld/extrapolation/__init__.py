"""The paper's trajectory extrapolation as a pure library (numpy/scipy, no I/O).

Ebel, Maaß, Zuther, Sheikhi: "Trajectory Extrapolation for Manual Robot Remote Welding",
Robotics 2021, 10(2), 77, Section 3, as read in the project's SPEC.md:

1. linear direction by QR and its residual, Eq. (1)-(2): :func:`fit_linear_direction`;
2. straight line or pattern from the residual RMS: :func:`classify_residual`; a line is
   continued by Eq. (3);
3. the dominant period by the sampled ACF, Eq. (4)-(5): :func:`sampled_acf_period`, with the
   full ACF (:func:`acf_direct`, :func:`acf_fft`) as references;
4. the periodic spline of the last period, Eq. (6)-(16): :class:`PeriodicSpline`,
   :func:`spline_through_last_period`;
5. amplitude from the last three periods, Eq. (17)-(18): :func:`amplitude_correction`;
6. composition with the blending term, Eq. (19)-(20): :class:`AxisExtrapolation`, :class:`Blend`;
7. x and the angles held: :class:`ExtrapolationModel`.

:class:`Extrapolator` runs the steps with interchangeable strategies;
:func:`make_method` builds a named method: ``"paper"`` (as published) or ``"teleweld"``
(the improved default, :func:`teleweld_method`).
"""

from teleweld.extrapolation._acf import (
    PeriodEstimate,
    acf_at,
    acf_direct,
    acf_fft,
    highest_acf_peak,
    overlap_normalised_acf,
    refine_period,
    sampled_acf_period,
)
from teleweld.extrapolation._amplitude import (
    AmplitudeCorrection,
    amplitude_correction,
    period_extremes,
)
from teleweld.extrapolation._blend import Blend
from teleweld.extrapolation._decision import (
    MotionDecision,
    classify_residual,
    principal_rms,
    residual_rms,
)
from teleweld.extrapolation._errors import (
    ExtrapolationError,
    InsufficientDataError,
    NoPatternError,
)
from teleweld.extrapolation._improved import (
    FoldedLeastSquaresSpline,
    JointDecision,
    JointRefinedPeriod,
    NoAmplitudeCorrection,
    VelocityBlend,
    fundamental_lag,
    joint_fundamental_lag,
    measured_velocity,
    principal_direction,
    teleweld_method,
)
from teleweld.extrapolation._linear import LinearFit, fit_linear_direction
from teleweld.extrapolation._method import (
    DEFAULT_METHOD,
    METHODS,
    AmplitudeStrategy,
    BlendStrategy,
    DecisionStrategy,
    Extrapolator,
    FullACFPeriod,
    LastPeriodSpline,
    MedianExtremesAmplitude,
    Method,
    Model,
    PerAxisDecision,
    PeriodStrategy,
    PositionBlend,
    SampledACFPeriod,
    ShapeStrategy,
    check_window,
    make_method,
    paper_method,
)
from teleweld.extrapolation._model import AXES, AxisExtrapolation, ExtrapolationModel
from teleweld.extrapolation._params import ExtrapolationParams
from teleweld.extrapolation._spline import (
    CyclicSplineSystem,
    PeriodicSpline,
    spline_through_last_period,
)

__all__ = [
    "AXES",
    "DEFAULT_METHOD",
    "METHODS",
    "AmplitudeCorrection",
    "AmplitudeStrategy",
    "AxisExtrapolation",
    "Blend",
    "BlendStrategy",
    "CyclicSplineSystem",
    "DecisionStrategy",
    "ExtrapolationError",
    "ExtrapolationModel",
    "ExtrapolationParams",
    "Extrapolator",
    "FoldedLeastSquaresSpline",
    "FullACFPeriod",
    "InsufficientDataError",
    "JointDecision",
    "JointRefinedPeriod",
    "LastPeriodSpline",
    "LinearFit",
    "MedianExtremesAmplitude",
    "Method",
    "Model",
    "MotionDecision",
    "NoAmplitudeCorrection",
    "NoPatternError",
    "PerAxisDecision",
    "PeriodEstimate",
    "PeriodStrategy",
    "PeriodicSpline",
    "PositionBlend",
    "SampledACFPeriod",
    "ShapeStrategy",
    "VelocityBlend",
    "acf_at",
    "acf_direct",
    "acf_fft",
    "amplitude_correction",
    "check_window",
    "classify_residual",
    "fit_linear_direction",
    "fundamental_lag",
    "highest_acf_peak",
    "joint_fundamental_lag",
    "make_method",
    "measured_velocity",
    "overlap_normalised_acf",
    "paper_method",
    "period_extremes",
    "principal_direction",
    "principal_rms",
    "refine_period",
    "residual_rms",
    "sampled_acf_period",
    "spline_through_last_period",
    "teleweld_method",
]
