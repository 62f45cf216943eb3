"""Recording CSV reader/writer, grid resampling and the fit window.

Truths used here: arrays generated in the test (round trip), hand-written CSV text whose line
numbers are counted by construction (errors), and closed-form signals with a textbook error
bound for cubic-spline interpolation (resampling).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from teleweld.recording import (
    COLUMNS,
    Recording,
    RecordingError,
    read_recording,
    resample,
    uniform_window,
    write_recording,
)

T = 0.004  # the robot's sample time (s)
HEADER = ",".join(COLUMNS)


def _write(tmp_path: Path, text: str, name: str = "rec.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _read_error(path: Path) -> RecordingError:
    with pytest.raises(RecordingError) as info:
        read_recording(path)
    return info.value


# --------------------------------------------------------------------------- round trip


def test_write_read_round_trip_keeps_values_extra_columns_and_skips_comments(tmp_path):
    rng = np.random.default_rng(20210577)
    n = 300
    t = 1.5 + np.arange(n) * T
    poses = rng.uniform(-400.0, 400.0, size=(n, 6))
    truth_y = rng.normal(size=n)
    speed = rng.uniform(0.0, 10.0, size=n)
    path = tmp_path / "nested" / "rec.csv"  # write_recording creates parent folders
    write_recording(
        path,
        t,
        poses,
        extra={"truth_y": truth_y, "speed": speed},
        comments=["made by a test", "second comment"],
    )

    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0] == "# made by a test"
    assert lines[1] == "# second comment"
    assert lines[2] == HEADER + ",truth_y,speed"

    rec = read_recording(path)
    # precision=6 writes 6 decimals: each value is off by at most half a unit in the 6th.
    atol = 0.5e-6 + 1e-12
    np.testing.assert_allclose(rec.t, t, rtol=0, atol=atol)
    np.testing.assert_allclose(rec.poses, poses, rtol=0, atol=atol)
    assert set(rec.extra) == {"truth_y", "speed"}
    np.testing.assert_allclose(rec.extra["truth_y"], truth_y, rtol=0, atol=atol)
    np.testing.assert_allclose(rec.extra["speed"], speed, rtol=0, atol=atol)
    assert rec.path == str(path)
    assert rec.duration == pytest.approx((n - 1) * T, abs=1e-9)
    assert rec.median_interval() == pytest.approx(T, abs=1e-9)


def test_round_trip_with_lower_precision_is_within_half_a_unit(tmp_path):
    rng = np.random.default_rng(7)
    t = np.arange(50) * 0.02
    poses = rng.normal(scale=50.0, size=(50, 6))
    write_recording(tmp_path / "r.csv", t, poses, precision=3)
    rec = read_recording(tmp_path / "r.csv")
    np.testing.assert_allclose(rec.poses, poses, rtol=0, atol=0.5e-3 + 1e-9)
    assert rec.extra == {}


def test_comments_blank_lines_spaces_and_crlf_are_accepted(tmp_path):
    text = (
        "# a recording\r\n"
        "\r\n"
        " t , x , y , z , a , b , c \r\n"
        "0.000, 1, 2, 3, 4, 5, 6\r\n"
        "   # an indented comment between samples\r\n"
        "\r\n"
        "0.004, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5\r\n"
    )
    rec = read_recording(_write(tmp_path, text))
    np.testing.assert_array_equal(rec.t, [0.0, 0.004])
    np.testing.assert_array_equal(rec.poses, [[1, 2, 3, 4, 5, 6], [1.5, 2.5, 3.5, 4.5, 5.5, 6.5]])


def test_columns_in_any_order_are_mapped_by_name(tmp_path):
    text = "c,b,a,z,y,x,t\n6,5,4,3,2,1,0\n16,15,14,13,12,11,0.5\n"
    rec = read_recording(_write(tmp_path, text))
    np.testing.assert_array_equal(rec.t, [0.0, 0.5])
    np.testing.assert_array_equal(rec.poses[1], [11, 12, 13, 14, 15, 16])


def test_integer_and_flag_columns_are_written_as_integers(tmp_path):
    # the robot's IPOC is a counter (KUKA: milliseconds, up to 2**32), a held flag 0/1
    t = np.arange(4) * T
    ipoc = np.array([4294967288, 4294967292, 0, 4], dtype=np.int64)
    held = np.array([False, True, True, False])
    path = tmp_path / "executed.csv"
    write_recording(path, t, np.zeros((4, 6)), extra={"ipoc": ipoc, "held": held, "v": t * 2})
    rows = [line.split(",") for line in path.read_text().splitlines()[1:]]
    assert [r[7:9] for r in rows] == [
        ["4294967288", "0"],
        ["4294967292", "1"],
        ["0", "1"],
        ["4", "0"],
    ]
    assert rows[1][9] == "0.008000"  # a float column keeps its decimals
    np.testing.assert_array_equal(read_recording(path).extra["ipoc"], ipoc)
    with pytest.raises(ValueError, match="2\\*\\*53"):
        write_recording(path, t[:1], np.zeros((1, 6)), extra={"n": np.array([2**60])})


def test_non_numeric_extra_columns_are_ignored_without_error(tmp_path):
    text = (
        f"{HEADER},label,truth_y,note\n"
        "0.0,0,0,0,0,0,0,start,1.25,ok\n"
        "0.1,1,1,1,1,1,1,weave,2.5,n/a\n"
        "0.2,2,2,2,2,2,2,end,3.75,7\n"
    )
    rec = read_recording(_write(tmp_path, text))
    # 'label' is text throughout, 'note' is partly text: both are ignored, never an error.
    assert set(rec.extra) == {"truth_y"}
    np.testing.assert_array_equal(rec.extra["truth_y"], [1.25, 2.5, 3.75])
    np.testing.assert_array_equal(rec.poses[:, 0], [0, 1, 2])


def test_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbf" + f"{HEADER}\n0,1,2,3,4,5,6\n".encode())
    rec = read_recording(path)
    np.testing.assert_array_equal(rec.poses[0], [1, 2, 3, 4, 5, 6])


# --------------------------------------------------------------------------- bad input

# Each case: file text, the line the error must name (counting comments and blank lines),
# and fragments the message must contain.
BAD_FILES = {
    "missing column": (
        "# comment\n\n# another\nt,x,y,a,b,c\n0,0,0,0,0,0\n",
        4,
        ["missing column 'z'", "t,x,y,z,a,b,c"],
    ),
    "missing columns": (
        "time,x,y\n0,1,2\n",
        1,
        ["missing columns 't', 'z', 'a', 'b', 'c'"],
    ),
    "repeated column": (
        f"{HEADER},y\n0,0,0,0,0,0,0,0\n",
        1,
        ["repeats a column"],
    ),
    "too few fields": (
        f"# c\n{HEADER}\n0,0,0,0,0,0,0\n\n# mid comment\n0.004,1,2,3,4,5\n",
        6,
        ["has 6 fields", "header (line 2) has 7"],
    ),
    "too many fields": (
        f"\n\n{HEADER}\n0,0,0,0,0,0,0,9\n",
        4,
        ["has 8 fields", "header (line 3) has 7"],
    ),
    "non-numeric value": (
        f"{HEADER}\n# c\n0,0,0,0,0,0,0\n\n0.004,0,abc,0,0,0,0\n",
        5,
        ["column 'y' is not a number", "'abc'"],
    ),
    "empty time": (
        f"{HEADER}\n,0,0,0,0,0,0\n",
        2,
        ["column 't' is not a number", "''"],
    ),
    "nan value": (
        f"# c\n{HEADER}\n0,0,0,0,0,0,0\n# c\n0.004,0,0,nan,0,0,0\n",
        5,
        ["column 'z'", "nan", "finite"],
    ),
    "NaN in time": (
        f"{HEADER}\n\nNaN,0,0,0,0,0,0\n",
        3,
        ["column 't'", "NaN", "finite"],
    ),
    "inf value": (
        f"{HEADER}\n0,0,0,0,0,0,0\n\n\n0.004,0,0,0,inf,0,0\n",
        5,
        ["column 'a'", "inf", "finite"],
    ),
    "negative infinity": (
        f"{HEADER}\n0,0,0,0,0,0,-Infinity\n",
        2,
        ["column 'c'", "-Infinity", "finite"],
    ),
    "duplicate time": (
        f"# c\n{HEADER}\n0,0,0,0,0,0,0\n0.004,0,0,0,0,0,0\n# c\n\n0.004,1,1,1,1,1,1\n",
        7,
        ["duplicate time 0.004 s", "also on line 4"],
    ),
    "decreasing time": (
        f"{HEADER}\n0,0,0,0,0,0,0\n\n0.008,0,0,0,0,0,0\n# c\n0.004,0,0,0,0,0,0\n",
        6,
        ["time 0.004 s is before the previous sample's 0.008 s", "(line 4)", "increase"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_file_names_line_and_problem(tmp_path, case):
    text, line, fragments = BAD_FILES[case]
    path = _write(tmp_path, text)
    error = _read_error(path)
    message = str(error)
    assert isinstance(error, ValueError)
    assert error.line == line
    assert message.startswith(f"{path} line {line}: "), message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "is empty"),
        ("\n\n   \n", "is empty"),
        ("# only\n# comments\n", "is empty"),
        (f"# c\n{HEADER}\n\n", "has a header but no samples"),
    ],
    ids=["empty", "blank lines", "comments only", "header only"],
)
def test_file_without_samples(tmp_path, text, fragment):
    path = _write(tmp_path, text)
    error = _read_error(path)
    assert fragment in str(error)
    assert str(error).startswith(f"{path}: ")
    if fragment == "is empty":
        assert HEADER in str(error)  # says what a recording needs


def test_missing_file(tmp_path):
    path = tmp_path / "nope.csv"
    error = _read_error(path)
    assert str(error) == f"{path}: no such file"
    assert error.line is None


def test_a_folder_is_not_a_recording(tmp_path):
    error = _read_error(tmp_path)
    assert "cannot read the file" in str(error)


# --------------------------------------------------------------------------- resample


def test_resample_on_grid_takes_samples_as_they_are():
    rng = np.random.default_rng(3)
    t = np.arange(1000) * T
    values = rng.normal(size=(1000, 6))
    # Every fifth sample, with grid times computed another way (tiny float differences).
    grid = 0.4 + np.arange(100) * (5 * T)
    out, interpolated = resample(t, values, grid)
    assert interpolated is False
    np.testing.assert_array_equal(out, values[100 : 100 + 5 * 100 : 5])


def test_resample_within_tolerance_counts_as_on_grid():
    t = np.arange(100) * T
    values = np.arange(100.0)
    out, interpolated = resample(t, values, t[10:20] + 4e-7, tolerance=1e-6)
    assert interpolated is False
    np.testing.assert_array_equal(out, values[10:20])
    _, interpolated = resample(t, values, t[10:20] + 4e-6, tolerance=1e-6)
    assert interpolated is True


def test_resample_50_to_250_hz_matches_closed_form_sine():
    # f(t) = A sin(2π t) sampled at h = 20 ms, evaluated on the 4 ms grid.
    amplitude, h = 3.0, 0.02
    t = np.arange(501) * h  # 0 .. 10 s
    grid = np.arange(2501) * T
    f = amplitude * np.sin(2 * np.pi * t)
    out, interpolated = resample(t, f, grid)
    assert interpolated is True
    error = np.abs(out - amplitude * np.sin(2 * np.pi * grid))
    # Hall & Meyer (1976): a cubic interpolating spline with exact end derivatives is within
    # (5/384)·h⁴·max|f''''| of f. Not-a-knot ends perturb the spline only near the ends (the
    # perturbation decays by 2 − √3 per interval), so away from them the same bound holds; at
    # the ends allow twice that. Here the bound is 9.7 µm; a linear interpolation would be off
    # by h²/8·max|f''| ≈ 5.9 mm, a wrong-by-one-sample grid by A·2π·h ≈ 0.38 mm.
    bound = 5 / 384 * h**4 * amplitude * (2 * np.pi) ** 4
    interior = (grid > 10 * h) & (grid < t[-1] - 10 * h)
    assert error[interior].max() <= bound
    assert error.max() <= 2 * bound


def test_resample_of_pose_columns_keeps_shape():
    t = np.arange(200) * 0.02
    poses = np.column_stack([np.sin(t), np.cos(t), t, t**2, -t, np.full_like(t, 5.0)])
    grid = np.linspace(1.0, 3.0, 77)
    out, interpolated = resample(t, poses, grid)
    assert interpolated is True
    assert out.shape == (77, 6)
    # A cubic spline reproduces polynomials up to degree 3 exactly (not-a-knot ends too).
    np.testing.assert_allclose(out[:, 2:], np.column_stack([grid, grid**2, -grid, 5 + 0 * grid]))


@pytest.mark.parametrize(
    "grid",
    [np.array([-0.01, 0.0, 0.01]), np.array([3.9, 3.98, 4.01]), np.array([4.5])],
    ids=["before", "after", "entirely after"],
)
def test_resample_outside_the_samples_raises(grid):
    t = np.arange(201) * 0.02  # 0 .. 4 s
    with pytest.raises(ValueError, match=r"reaches outside the samples 0\.\.4 s"):
        resample(t, np.sin(t), grid)


def test_resample_unsorted_grid_with_a_time_outside_raises():
    t = np.arange(201) * 0.02  # 0 .. 4 s
    with pytest.raises(ValueError, match="outside the samples"):
        resample(t, np.sin(t), np.array([1.0, 4.5, 2.0]))


# --------------------------------------------------------------------------- uniform_window


def _closed_form(t: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [
            np.full_like(t, 12.0),
            2.0 * np.sin(2 * np.pi * t / 1.3),
            1.5 * t,
            np.cos(t),
            np.zeros_like(t),
            90.0 + 0.1 * t,
        ]
    )


def _closed_form_recording(rate_hz: float, duration_s: float) -> Recording:
    t = np.arange(round(duration_s * rate_hz) + 1) / rate_hz
    return Recording(t=t, poses=_closed_form(t), path="closed-form.csv")


def test_uniform_window_on_grid_ends_at_end_with_requested_samples():
    rec = _closed_form_recording(250.0, 20.0)
    t, poses, resampled = uniform_window(rec, 12.0, T, 1001)
    assert resampled is False
    assert t.shape == (1001,)
    assert t[-1] == 12.0
    assert t[0] == pytest.approx(8.0, abs=1e-12)
    np.testing.assert_allclose(np.diff(t), T, rtol=0, atol=1e-12)
    np.testing.assert_allclose(poses, _closed_form(t), rtol=0, atol=1e-12)


def test_uniform_window_off_grid_is_interpolated_and_ends_exactly_at_end():
    rec = _closed_form_recording(50.0, 20.0)
    end = 12.0123  # not on the 50 Hz grid
    t, poses, resampled = uniform_window(rec, end, T, 2500)
    assert resampled is True
    assert t.shape == (2500,)
    assert t[-1] == end
    np.testing.assert_allclose(np.diff(t), T, rtol=0, atol=1e-12)
    # Spline bound as above: (5/384)·h⁴·max|f''''| for the largest f'''' among the columns
    # (the 2 mm weave of period 1.3 s), far from the ends of the recording.
    bound = 5 / 384 * 0.02**4 * 2.0 * (2 * np.pi / 1.3) ** 4
    np.testing.assert_allclose(poses, _closed_form(t), rtol=0, atol=bound)


def test_uniform_window_can_end_at_the_last_sample_and_start_at_the_first():
    rec = _closed_form_recording(250.0, 15.0)
    t, poses, resampled = uniform_window(rec, 15.0, T, 3751)
    assert resampled is False
    assert t[0] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(poses, rec.poses, rtol=0, atol=0)


def test_uniform_window_with_too_little_data_says_how_much_there_is_and_is_needed():
    rec = _closed_form_recording(250.0, 10.0)
    with pytest.raises(RecordingError) as info:
        uniform_window(rec, 8.0, T, 3750)  # the 15 s window: 3750 samples of 4 ms
    message = str(info.value)
    # Samples at 0, 4 ms, …, 8 s: 2001 of them, covering 2001 × 4 ms = 8.004 s.
    assert "recording has 2001 samples (8.004 s at 4 ms) up to t=8 s" in message
    assert "needs 3750 samples (15 s at 4 ms)" in message
    assert message.startswith("closed-form.csv: ")


@pytest.mark.parametrize("end", [-0.5, 10.5, math.inf, -math.inf])
def test_uniform_window_end_outside_the_recording(end):
    rec = _closed_form_recording(250.0, 10.0)
    with pytest.raises(RecordingError, match=r"outside the recording \(0 to 10 s\)"):
        uniform_window(rec, end, T, 10)


def test_uniform_window_rejects_nan_end():
    rec = _closed_form_recording(250.0, 20.0)
    with pytest.raises(RecordingError):
        uniform_window(rec, math.nan, T, 100)
