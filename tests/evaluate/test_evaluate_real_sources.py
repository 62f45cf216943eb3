"""Readers and shaping of the two added real sources, on bytes built here."""

import io
import os
import pickle

import numpy as np
import pytest

from teleweld.evaluate import parse_watch_npy, parse_xsens_txt, sensor_case

XSENS = """// Start Time: 0
// Sample rate: 120.0Hz
// Scenario: 5.9
Counter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tMag_X\t
1\t-9.4\t-1.2\t-1.9\t0.01\t0.02\t0.03\t0.8\t
2\t-9.5\t-1.1\t-1.7\t0.04\t0.05\t0.06\t0.8\t
3\t-9.6\t-1.0\t-1.8\t0.07\t0.08\t0.09\t0.8\t
"""


def test_xsens_export_is_read_by_column_name():
    rate, acc, gyr = parse_xsens_txt(XSENS.encode())
    assert rate == 120.0
    np.testing.assert_array_equal(acc[:, 1], [-1.2, -1.1, -1.0])
    np.testing.assert_array_equal(gyr[2], [0.07, 0.08, 0.09])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (XSENS.replace("// Sample rate: 120.0Hz\n", ""), "Sample rate"),
        (XSENS.replace("2\t-9.5", "2\tx9.5"), "line 6: a data row must be numeric"),
        (XSENS.replace("Gyr_Z", "Gyr_W"), "needs the columns"),
    ],
)
def test_a_bad_xsens_export_says_what_is_wrong(text, message):
    with pytest.raises(ValueError, match=message):
        parse_xsens_txt(text)


def _npy(value) -> bytes:
    stream = io.BytesIO()
    np.save(stream, np.array(value, dtype=object), allow_pickle=True)
    return stream.getvalue()


def test_watch_data_set_is_read_without_unpickling_code():
    series = [np.arange(12.0).reshape(2, 6), np.ones((3, 6))]
    data = {"X": series, "y": np.array([0, 1]), "y_labels": ["PEN", "ABD"], "subject": [1, 2]}
    got = parse_watch_npy(_npy(data))
    np.testing.assert_array_equal(got["X"][0], series[0])
    assert list(got["y_labels"]) == ["PEN", "ABD"]


class _Payload:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def test_a_pickle_that_calls_a_function_is_refused():
    stream = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        stream, {"descr": "|O", "fortran_order": False, "shape": ()}
    )
    stream.write(pickle.dumps(_Payload()))
    with pytest.raises(ValueError, match="refusing to load"):
        parse_watch_npy(stream.getvalue())


def test_sensor_case_scales_the_lateral_channel_to_the_fit_windows_rms():
    # A 50 Hz sine of any amplitude becomes a weave of RMS 4 mm over the 15 s fit window.
    t = np.arange(0, 30.0, 0.02)
    signal = np.column_stack([0.3 * np.sin(2 * np.pi * t / 1.7), 0.1 * np.cos(2 * np.pi * t / 1.7)])
    case = sensor_case(
        t, signal, name="s", activation_s=15.0, source="seglearn", label="x → y", unit="g"
    )
    fit = case.poses[case.activation_index - 3750 : case.activation_index + 1, 1]
    assert np.sqrt(np.mean((fit - fit.mean()) ** 2)) == pytest.approx(4.0, rel=1e-6)
    # One gain for both channels: z keeps a third of y's amplitude (plus the travel).
    z = case.poses[:, 2] - 4.0 * 0.004 * np.arange(case.poses.shape[0])
    assert np.ptp(z[1000:5000]) / np.ptp(case.poses[1000:5000, 1]) == pytest.approx(1 / 3, rel=1e-3)
