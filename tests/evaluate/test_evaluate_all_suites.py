"""The default method on every case of every suite: periods in range, no step beyond the hand's.

Two properties that must hold everywhere, not on the median:

- no returned period leaves the plausible weave range of :class:`TeleweldParams`
  (0.25-6 s by default), the only periods a weld may be continued with;
- at activation the command's largest per-step velocity change over the first 0.1 s, on the
  raw 4 ms steps, is at most the hand's own 99th percentile over its last second
  (:func:`activation_step_ratio`), both at the suite's press and at a press placed where the
  hand accelerates hardest (the sample of largest |second difference| within ±0.5 s).

The real track (recorded human motion) is a suite too: the same two properties on each of its
cases, at its press and at the hardest-accelerating one in the half second after it.
"""

import numpy as np
import pytest

from teleweld.evaluate import (
    SUITES,
    activation_step_ratio,
    load_real_track,
    suite_cases,
    synthesize_case,
)
from teleweld.extrapolation import NoPatternError, TeleweldParams, make_method

pytestmark = pytest.mark.slow

T = 0.004


def _presses(poses, activation_index):
    """The suite's press, and a press where the hand accelerates hardest nearby."""
    around = poses[activation_index - 127 : activation_index + 127, :3]
    steps = np.linalg.norm(np.diff(around, 2, axis=0), axis=1)
    return {
        "suite": activation_index,
        "accelerating": activation_index - 125 + int(np.argmax(steps)),
    }


@pytest.mark.parametrize("suite", sorted(SUITES))
def test_every_case_keeps_the_period_in_range_and_the_hands_own_steps(suite):
    config = SUITES[suite]
    settings = TeleweldParams()
    method = make_method("teleweld")
    checked = 0
    for case in suite_cases(config):
        weld = synthesize_case(case, config, T)
        for press, index in _presses(weld.poses, round(config.activation_s / T)).items():
            checked += _check(
                method, settings, weld.poses[: index + 1], f"{suite}: {case.label}, {press} press"
            )
    assert checked >= len(suite_cases(config))  # refusals are the exception, not the rule


def _check(method, settings, measured, where):
    """Fit on ``measured``; the period in range and no step beyond the hand's. 1 if fitted."""
    try:
        model = method.fit(measured)
    except NoPatternError as exc:
        assert "no steady rhythm" in str(exc), (where, str(exc))
        return 0
    if model.period_s is not None:
        assert settings.min_period_s <= model.period_s <= settings.max_period_s, where
    ratio = activation_step_ratio(measured, model.horizon(np.arange(30)))
    assert ratio <= 1.0 + 1e-9, f"{where}: {ratio:.3f} x the hand's p99"
    return 1


@pytest.mark.real_data
def test_every_real_case_keeps_the_period_in_range_and_the_hands_own_steps():
    track = load_real_track()
    settings = TeleweldParams()
    method = make_method("teleweld")
    checked = 0
    for case in track.cases:
        # the window ends at the case's press, which has exactly a fit window before it:
        # the accelerating press is sought in the half second after it (the person's own
        # continuation is there)
        ia = case.activation_index
        later = max(ia, _presses(case.poses, ia + 125)["accelerating"])
        for press, index in (("case's", ia), ("accelerating", later)):
            where = f"real: {case.source} {case.name}, {press} press"
            checked += _check(method, settings, case.poses[: index + 1], where)
    # every source's cases, a few refusals at most (the report lists them)
    assert checked >= 2 * len(track.cases) - 10
