"""``teleweld track --video`` streams pose datagrams the service's decoder accepts."""

import socket

import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cli._app import app
from teleweld.tracking import render_marker_video, welder_scene, write_calibration
from teleweld.wire import decode_pose

runner = CliRunner()


@pytest.fixture(scope="module")
def clip(tmp_path_factory, hand_50hz):
    _, poses = hand_50hz
    scene = welder_scene(640, 480)
    folder = tmp_path_factory.mktemp("clip")
    render_marker_video(folder / "clip.avi", scene, poses[:60], hidden=[7, 8, 9])
    write_calibration(folder / "cam.toml", scene.calibration)
    return folder, poses[:60]


def test_track_video_sends_one_datagram_per_pose(clip):
    folder, _ = clip
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(0.5)
    port = receiver.getsockname()[1]
    try:
        result = runner.invoke(
            app,
            [
                "track",
                "--video",
                str(folder / "clip.avi"),
                "--calibration",
                str(folder / "cam.toml"),
                "--as-fast",
                "--port",
                str(port),
            ],
        )
        received = []
        while True:
            try:
                received.append(decode_pose(receiver.recv(4096)))
            except TimeoutError:
                break
    finally:
        receiver.close()
    assert result.exit_code == 0, result.output
    assert "60 frames, 57 poses; lost: no-marker 3, reprojection 0, jump 0" in result.output
    assert len(received) == 57
    seqs = [m.seq for m in received]
    assert seqs == [k for k in range(60) if k not in (7, 8, 9)]
    # Without --camera-pose the pose is the marker in the camera frame: z is the distance.
    depth = np.array([m.pose[2] for m in received])
    assert np.all((depth > 450) & (depth < 560))
    times = np.array([m.t for m in received])
    np.testing.assert_allclose(times, np.array(seqs) / 50.0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--video", "/nonexistent/clip.avi"], "/nonexistent/clip.avi: no such file"),
        (["--camera", "0", "--video", "x.avi"], "either --camera or --video"),
        (["--camera", "0"], "a camera needs --calibration"),
        # the option as the user typed it, not the parameter class's field name
        (
            ["--video", "x.avi", "--marker-mm", "0"],
            "error: --marker-mm must be a finite number > 0",
        ),
        (["--video", "x.avi", "--max-jump-mm", "-1"], "error: --max-jump-mm must be a finite"),
    ],
)
def test_bad_input_is_one_line(args, message):
    result = runner.invoke(app, ["track", *args])
    assert result.exit_code == 2
    assert message in result.output


def test_a_bad_board_names_the_options_of_calibrate_camera(tmp_path):
    result = runner.invoke(
        app, ["calibrate-camera", "x.png", "--square-mm", "-3", "-o", str(tmp_path / "c.toml")]
    )
    assert result.exit_code == 2
    assert "--marker-mm (22.0) must be > 0 and smaller than --square-mm (-3.0)" in result.output


def test_bad_calibration_and_junk_video(clip, tmp_path):
    folder, _ = clip
    bad = tmp_path / "cam.toml"
    bad.write_text(
        "image_size = [640, 480]\ncamera_matrix = [[1, 0, 0]]\ndistortion = [0, 0, 0, 0]\n"
    )
    result = runner.invoke(
        app, ["track", "--video", str(folder / "clip.avi"), "--calibration", str(bad)]
    )
    assert result.exit_code == 2 and "field 'camera_matrix' must have shape (3, 3)" in result.output
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"\x00" * 4096)
    result = runner.invoke(app, ["track", "--video", str(junk)])
    assert result.exit_code == 2 and "cannot read a video frame" in result.output
