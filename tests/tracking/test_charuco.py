"""ChArUco calibration recovers a known camera from rendered board views."""

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cli._app import app
from teleweld.tracking import (
    CalibrationError,
    CameraCalibration,
    CharucoBoardSpec,
    calibrate_charuco,
    matrix_from_pose,
    read_calibration,
    render_board_view,
)

TRUE = CameraCalibration(
    np.array([[700.0, 0.0, 330.0], [0.0, 690.0, 235.0], [0.0, 0.0, 1.0]]), np.zeros(5), (640, 480)
)


def _views(spec, n=12, seed=1):
    rng = np.random.default_rng(seed)
    centre = np.eye(4)
    centre[:3, 3] = [-spec.squares_x * spec.square_mm / 2, -spec.squares_y * spec.square_mm / 2, 0]
    views = []
    for _ in range(n):
        pose = [*rng.uniform(-20, 20, 2), 450 + rng.uniform(-50, 50), *rng.uniform(-25, 25, 3)]
        views.append(render_board_view(spec, TRUE, matrix_from_pose(pose) @ centre, rng=rng))
    return views


def test_calibration_recovers_the_camera():
    spec = CharucoBoardSpec()
    cal, used = calibrate_charuco(_views(spec), spec)
    assert used == 12 and cal.image_size == (640, 480)
    m = cal.camera_matrix
    assert m[0, 0] == pytest.approx(700.0, rel=0.01) and m[1, 1] == pytest.approx(690.0, rel=0.01)
    assert m[0, 2] == pytest.approx(330.0, abs=8.0) and m[1, 2] == pytest.approx(235.0, abs=8.0)
    assert cal.rms_px < 0.5


def test_too_few_views_and_the_wrong_board_are_named():
    spec = CharucoBoardSpec()
    with pytest.raises(CalibrationError, match="only 2 of 2 views"):
        calibrate_charuco(_views(spec, n=2), spec)
    other = CharucoBoardSpec(dictionary="DICT_4X4_50")
    with pytest.raises(CalibrationError, match="check the board size, squares and dictionary"):
        calibrate_charuco(_views(spec, n=4), other)


def test_cli_writes_a_calibration_the_tracker_reads(tmp_path):
    paths = []
    for k, view in enumerate(_views(CharucoBoardSpec(), n=8)):
        paths.append(tmp_path / f"view{k}.png")
        cv2.imwrite(str(paths[-1]), view)
    out = tmp_path / "cam.toml"
    result = CliRunner().invoke(app, ["calibrate-camera", *map(str, paths), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "calibrated from 8 of 8 views" in result.output
    cal = read_calibration(out)
    assert cal.camera_matrix[0, 0] == pytest.approx(700.0, rel=0.02)
    bad = CliRunner().invoke(app, ["calibrate-camera", str(tmp_path / "none.png"), "-o", str(out)])
    assert bad.exit_code == 2 and "cannot read it as an image" in bad.output


def test_cli_calibrates_from_a_video(tmp_path):
    path = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (640, 480))
    for view in _views(CharucoBoardSpec(), n=12, seed=4):
        writer.write(cv2.cvtColor(view, cv2.COLOR_GRAY2BGR))
    writer.release()
    out = tmp_path / "cam.toml"
    result = CliRunner().invoke(
        app, ["calibrate-camera", str(path), "--every", "2", "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "of 6 views" in result.output
    assert read_calibration(out).camera_matrix[1, 1] == pytest.approx(690.0, rel=0.02)
