"""The camera calibration TOML: round trip and clear errors for bad files."""

import numpy as np
import pytest

pytest.importorskip("cv2")

from teleweld.tracking import (
    CalibrationError,
    CameraCalibration,
    read_calibration,
    write_calibration,
)

GOOD = """\
image_size = [640, 480]
camera_matrix = [[800.0, 0.0, 320.0], [0.0, 790.0, 240.0], [0.0, 0.0, 1.0]]
distortion = [0.1, -0.2, 0.0, 0.0, 0.05]
rms_px = 0.3
"""


def test_reads_the_documented_layout(tmp_path):
    path = tmp_path / "cam.toml"
    path.write_text(GOOD)
    cal = read_calibration(path)
    assert cal.image_size == (640, 480) and cal.rms_px == 0.3
    np.testing.assert_array_equal(cal.camera_matrix[:2], [[800, 0, 320], [0, 790, 240]])
    np.testing.assert_array_equal(cal.distortion, [0.1, -0.2, 0, 0, 0.05])


def test_round_trip(tmp_path):
    cal = CameraCalibration(
        np.array([[812.25, 0.0, 331.5], [0.0, 809.125, 241.75], [0.0, 0.0, 1.0]]),
        np.array([0.01, -0.02, 0.001, 0.002, 0.003]),
        (640, 480),
        0.25,
    )
    path = tmp_path / "sub" / "cam.toml"
    write_calibration(path, cal, comment="test")
    back = read_calibration(path)
    np.testing.assert_array_equal(back.camera_matrix, cal.camera_matrix)
    np.testing.assert_array_equal(back.distortion, cal.distortion)
    assert back.image_size == cal.image_size and back.rms_px == cal.rms_px


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("image_size = [640, 480\n", "not valid TOML"),
        (GOOD.replace("rms_px = 0.3\n", "focal = 3\n"), "unknown field(s) focal"),
        (GOOD.replace("image_size = [640, 480]\n", ""), "field 'image_size' is missing"),
        (GOOD.replace("[640, 480]", "[640]"), "field 'image_size' must have shape (2,)"),
        (GOOD.replace("[640, 480]", "[640.5, 480]"), "'image_size' must be integers"),
        (GOOD.replace("800.0", "-800.0"), "focal lengths must be > 0"),
        (GOOD.replace("[0.0, 0.0, 1.0]]", "[0.0, 0.0, 2.0]]"), "camera_matrix must be [[fx"),
        (GOOD.replace("0.05]", "0.05, 1.0]"), "distortion must be 4, 5, 8, 12, 14"),
        (GOOD.replace("rms_px = 0.3", 'rms_px = "low"'), "field 'rms_px' is 'low'"),
        (GOOD.replace("distortion = [0.1", "distortion = [nan"), "non-finite"),
        (GOOD.replace("distortion = [0.1", 'distortion = ["a"'), "not numbers"),
    ],
)
def test_bad_files_name_the_file_and_field(tmp_path, text, message):
    path = tmp_path / "cam.toml"
    path.write_text(text)
    with pytest.raises(CalibrationError) as info:
        read_calibration(path)
    assert str(info.value).startswith(f"{path}: ")
    assert message in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(CalibrationError, match="no such file"):
        read_calibration(tmp_path / "none.toml")


def test_scaling_keeps_the_field_of_view():
    cal = CameraCalibration.pinhole(640, 480, 600.0)
    big = cal.scaled_to(1280, 960)
    np.testing.assert_allclose(big.camera_matrix[:2, :], [[1200, 0, 640], [0, 1200, 480]])
    with pytest.raises(CalibrationError, match="aspect ratio"):
        cal.scaled_to(1280, 720)
