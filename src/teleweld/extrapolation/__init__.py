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
:func:`make_method` builds a named method from the one registry, :data:`METHODS`:
``"paper"`` (as published), ``"teleweld"`` (the default, :func:`teleweld_method`: period and
shape complexity chosen by cross-validated prediction, periods only in a plausible weave
range, a C2 transition at the press) and ``"acf-spline"`` (the former default,
:func:`acf_spline_method`); peer methods register into it with :func:`register_method`.
The fitted :class:`ExtrapolationModel` has typed accessors (``period_s``,
``travel_velocity``, ``fit_s``, ``confidence``) beside its JSON ``summary()``.
:func:`transition_onto` is the C2 transition from a commanded state onto a model, for a
switch that follows the fit.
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
from teleweld.extrapolation._harmonic import HarmonicShape, line_harmonic_design
from teleweld.extrapolation._improved import (
    FoldedLeastSquaresSpline,
    JointDecision,
    JointRefinedPeriod,
    NoAmplitudeCorrection,
    VelocityBlend,
    acf_spline_method,
    fundamental_lag,
    joint_fundamental_lag,
    measured_velocity,
    principal_direction,
)
from teleweld.extrapolation._linear import LinearFit, fit_linear_direction
from teleweld.extrapolation._method import (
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
    paper_method,
)
from teleweld.extrapolation._model import AXES, AxisExtrapolation, ExtrapolationModel
from teleweld.extrapolation._params import ExtrapolationParams
from teleweld.extrapolation._registry import (
    CORE_METHODS,
    DEFAULT_METHOD,
    METHODS,
    MethodFactory,
    make_method,
    register_method,
)
from teleweld.extrapolation._rhythm import (
    RHYTHMS,
    drift_refined_period,
    refined_period,
    rhythm_by_forecast,
)
from teleweld.extrapolation._selection import (
    BlockStatistics,
    harmonic_columns,
    harmonic_variance,
    risk_selected_harmonics,
    rolling_origin_sse,
)
from teleweld.extrapolation._spline import (
    CyclicSplineSystem,
    PeriodicSpline,
    spline_through_last_period,
)
from teleweld.extrapolation._teleweld import (
    C2Blend,
    CrossValidatedPattern,
    HarmonicLeastSquares,
    PatternChoice,
    TeleweldParams,
    Trial,
    choose_pattern,
    judge_period,
    period_candidates,
    teleweld_method,
)
from teleweld.extrapolation._transition import (
    CatchUp,
    QuinticBlend,
    Transition,
    catch_up_from_gaps,
    hand_step_bound,
    measured_state,
    quintic_onto,
    state_window_for,
    step_bounds,
    transition_onto,
    transition_to_hand,
)

__all__ = [
    "AXES",
    "CORE_METHODS",
    "DEFAULT_METHOD",
    "METHODS",
    "RHYTHMS",
    "AmplitudeCorrection",
    "AmplitudeStrategy",
    "AxisExtrapolation",
    "Blend",
    "BlendStrategy",
    "BlockStatistics",
    "C2Blend",
    "CatchUp",
    "CrossValidatedPattern",
    "CyclicSplineSystem",
    "DecisionStrategy",
    "ExtrapolationError",
    "ExtrapolationModel",
    "ExtrapolationParams",
    "Extrapolator",
    "FoldedLeastSquaresSpline",
    "FullACFPeriod",
    "HarmonicLeastSquares",
    "HarmonicShape",
    "InsufficientDataError",
    "JointDecision",
    "JointRefinedPeriod",
    "LastPeriodSpline",
    "LinearFit",
    "MedianExtremesAmplitude",
    "Method",
    "MethodFactory",
    "Model",
    "MotionDecision",
    "NoAmplitudeCorrection",
    "NoPatternError",
    "PatternChoice",
    "PerAxisDecision",
    "PeriodEstimate",
    "PeriodStrategy",
    "PeriodicSpline",
    "PositionBlend",
    "QuinticBlend",
    "SampledACFPeriod",
    "ShapeStrategy",
    "TeleweldParams",
    "Transition",
    "Trial",
    "VelocityBlend",
    "acf_at",
    "acf_direct",
    "acf_fft",
    "acf_spline_method",
    "amplitude_correction",
    "catch_up_from_gaps",
    "check_window",
    "choose_pattern",
    "classify_residual",
    "drift_refined_period",
    "fit_linear_direction",
    "fundamental_lag",
    "hand_step_bound",
    "harmonic_columns",
    "harmonic_variance",
    "highest_acf_peak",
    "joint_fundamental_lag",
    "judge_period",
    "line_harmonic_design",
    "make_method",
    "measured_state",
    "measured_velocity",
    "overlap_normalised_acf",
    "paper_method",
    "period_candidates",
    "period_extremes",
    "principal_direction",
    "principal_rms",
    "quintic_onto",
    "refine_period",
    "refined_period",
    "register_method",
    "residual_rms",
    "rhythm_by_forecast",
    "risk_selected_harmonics",
    "rolling_origin_sse",
    "sampled_acf_period",
    "spline_through_last_period",
    "state_window_for",
    "step_bounds",
    "teleweld_method",
    "transition_onto",
    "transition_to_hand",
]
