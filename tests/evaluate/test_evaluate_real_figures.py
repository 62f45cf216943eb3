"""The real track's figures read the output the score reads."""

import matplotlib

from teleweld.evaluate import RealTrack, _real_figures, chirp_case, continuation_truth, score_real
from teleweld.extrapolation import make_method


def test_a_short_continuation_is_drawn_with_the_period_the_score_reports(tmp_path, monkeypatch):
    matplotlib.use("Agg")
    # 4 s of continuation (1000 samples): shorter than twice the settling time, which the
    # score handles (it reads the model on after the continuation's end)
    case = chirp_case(start_period_s=1.0, end_period_s=1.0, horizon_s=4.0, noise_mm=0.0)
    method = make_method("teleweld")
    model = method.fit(case.poses[: case.activation_index + 1])
    truth = continuation_truth(case.continuation[:, 1:3], case.sample_time)
    scored = score_real(model, case, truth)["output_period_s"]
    drawn_periods = []
    analyse = _real_figures.analyse_settled

    def spy(*args, **kwargs):
        result = analyse(*args, **kwargs)
        drawn_periods.append(result.period_samples * case.sample_time)
        return result

    monkeypatch.setattr(_real_figures, "analyse_settled", spy)
    track = RealTrack(cases=(case,), tremor={}, sources=())
    drawn = _real_figures.write_real_figures(track, {"teleweld": method}, tmp_path)
    assert [name for name, _ in drawn] == [
        "real_continuation_chirp.png",
        "real_shapes_chirp.png",
    ]
    assert all((tmp_path / name).stat().st_size > 0 for name, _ in drawn)
    # the model is line + periodic at 1 s: the score and the figure both read it
    assert abs(scored - 1.0) < 1e-3
    assert drawn_periods == [scored]
