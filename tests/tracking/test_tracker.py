"""The marker tracker on rendered video: pose error against the known trajectory, gates."""

import cv2
import numpy as np
import pytest

from teleweld.tracking import (
    MarkerTracker,
    RenderOptions,
    TrackerParams,
    VideoError,
    matrix_from_pose,
    read_video,
    render_marker,
    render_marker_video,
    rotation_angle_deg,
    welder_scene,
)


def _tracker(scene, **params):
    return MarkerTracker(
        scene.calibration,
        TrackerParams(**params),
        world_from_camera=scene.world_from_camera,
        marker_from_tool=scene.marker_from_tool,
    )


@pytest.fixture(scope="module")
def video(tmp_path_factory, hand_50hz):
    _, poses = hand_50hz
    scene = welder_scene(640, 480)
    path = tmp_path_factory.mktemp("video") / "marker.avi"
    hidden = list(range(40, 45))  # the welder's hand covers the marker for 0.1 s
    render_marker_video(path, scene, poses[:250], hidden=hidden, seed=5)
    return scene, path, poses[:250], hidden


def test_pose_error_on_rendered_video(video):
    scene, path, truth, hidden = video
    tracker = _tracker(scene)
    fps, frames = read_video(path)
    assert fps == 50.0
    position, depth, angle, statuses = [], [], [], []
    for k, (t, image) in enumerate(frames):
        assert t == pytest.approx(k / 50.0)
        result = tracker.track(image, t)
        statuses.append(result.status)
        if result.status != "ok":
            continue
        true = matrix_from_pose(truth[k])
        error = result.matrix[:3, 3] - true[:3, 3]
        position.append(np.hypot(error[1], error[2]))  # in the weld plane (y, z)
        depth.append(abs(error[0]))  # along the optical axis
        angle.append(rotation_angle_deg(result.matrix, true))
    assert len(statuses) == 250
    assert [k for k, s in enumerate(statuses) if s == "no-marker"] == hidden
    report = tracker.report()
    assert report.counts["no-marker"] == 5 and report.tracked == 245
    # The marker is about 50 px wide at 500 mm: a 0.1 px corner error is 0.04 mm across the
    # image and about 1 mm in depth (z^2 / (f * side) per pixel of apparent size).
    assert np.median(position) < 0.2 and np.percentile(position, 99) < 1.0
    assert np.median(depth) < 3.0
    assert np.median(angle) < 0.5 and np.percentile(angle, 99) < 1.5


def test_noiseless_frontal_view_is_almost_exact():
    scene = welder_scene(640, 480, tilt_deg=30.0)
    tracker = _tracker(scene)
    pose = [150.0, 20.0, -30.0, 0.0, 10.0, 0.0]
    options = RenderOptions(blur_px=0.0, noise=0.0, light_swing=0.0, gradient=0.0)
    image = render_marker(scene, scene.camera_from_marker(pose), options=options)
    result = tracker.track(image, 0.0)
    assert result.status == "ok"
    np.testing.assert_allclose(result.pose[1:3], pose[1:3], atol=0.3)
    assert result.reprojection_px < 0.5


def test_jump_gate_refuses_a_leap_and_recovers_after_a_gap():
    scene = welder_scene(640, 480)
    tracker = _tracker(scene, max_jump_mm=20.0, max_gap_s=0.1)
    images = [
        render_marker(scene, scene.camera_from_marker([150.0, y, 0.0, 0.0, 15.0, 0.0]))
        for y in (0.0, 5.0, 80.0)
    ]
    assert tracker.track(images[0], 0.00).status == "ok"
    assert tracker.track(images[1], 0.02).status == "ok"
    assert tracker.track(images[2], 0.04).status == "jump"  # 75 mm in 20 ms
    assert tracker.track(images[2], 0.06).status == "jump"
    assert tracker.track(images[2], 0.15).status == "ok"  # last accepted 0.13 s ago > gap
    assert tracker.report().counts == {"ok": 3, "jump": 2}


def test_reprojection_gate_refuses_corners_that_fit_no_square():
    scene = welder_scene(640, 480)
    tracker = _tracker(scene, max_reprojection_px=1.0)
    image = render_marker(scene, scene.camera_from_marker([150, 0, 0, 0, 15, 0]))
    corners = tracker.detect(image)
    assert tracker.from_corners(corners, 0.0).status == "ok"
    bent = corners.copy()
    bent[2] += [6.0, 4.0]  # one corner 7 px off: no planar square projects like that
    result = tracker.from_corners(bent, 0.02)
    assert result.status == "reprojection" and result.reprojection_px > 1.0


def test_wrong_image_size_and_unreadable_videos(tmp_path):
    scene = welder_scene(640, 480)
    tracker = _tracker(scene)
    with pytest.raises(ValueError, match="image is 320x240 but the calibration is for 640x480"):
        tracker.track(np.zeros((240, 320), np.uint8), 0.0)
    with pytest.raises(VideoError, match="no such file"):
        read_video(tmp_path / "none.avi")
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"this is not a video" * 100)
    with pytest.raises(VideoError, match="cannot read a video frame"):
        read_video(junk)


def test_edge_refinement_finds_the_corners_of_a_known_square():
    from teleweld.tracking._edges import refine_corners_by_edges

    # A dark quadrilateral drawn at 16x and averaged down: pixel values are its coverage.
    k, size = 16, 160
    truth = np.array([[40.3, 30.7], [120.1, 42.2], [108.4, 121.9], [28.8, 110.6]])
    big = np.full((size * k, size * k), 255, np.uint8)
    cv2.fillPoly(big, [np.round((truth + 0.5) * k - 0.5).astype(np.int32)], 0)
    image = cv2.GaussianBlur(
        cv2.resize(big, (size, size), interpolation=cv2.INTER_AREA), (0, 0), 1.0
    )
    rough = truth + np.random.default_rng(2).normal(0.0, 0.5, (4, 2))
    camera = np.array([[160.0, 0, 80], [0, 160.0, 80], [0, 0, 1]])
    refined = refine_corners_by_edges(image, rough, camera, np.zeros(5))
    np.testing.assert_allclose(refined, truth, atol=0.1)  # drawn exactly to 1/16 px


def test_lens_distortion_is_taken_out_of_the_pose():
    from teleweld.tracking import CameraCalibration

    scene = welder_scene(640, 480)
    ideal = render_marker(
        scene,
        scene.camera_from_marker([150.0, 120.0, 90.0, 0.0, 15.0, 0.0]),  # off-centre: bent most
        options=RenderOptions(noise=0.0, light_swing=0.0, gradient=0.0),
    )
    # The same view through a barrel-distorting lens: pixel u_d shows the ideal pixel
    # K * undistort(u_d), computed by OpenCV's own model.
    distortion = np.array([-0.25, 0.08, 0.0, 0.0, 0.0])
    camera = scene.calibration.camera_matrix
    grid = np.stack(np.meshgrid(np.arange(640.0), np.arange(480.0)), axis=-1).reshape(-1, 1, 2)
    source = cv2.undistortPoints(grid, camera, distortion, P=camera).reshape(480, 640, 2)
    bent = cv2.remap(
        ideal,
        source[..., 0].astype(np.float32),
        source[..., 1].astype(np.float32),
        cv2.INTER_LINEAR,
    )
    truth = matrix_from_pose([150.0, 120.0, 90.0, 0.0, 15.0, 0.0])
    errors = {}
    for name, dist in (("calibrated", distortion), ("ignored", np.zeros(5))):
        tracker = MarkerTracker(
            CameraCalibration(camera, dist, (640, 480)),
            world_from_camera=scene.world_from_camera,
            marker_from_tool=scene.marker_from_tool,
        )
        result = tracker.track(bent, 0.0)
        assert result.status == "ok"
        errors[name] = np.linalg.norm(result.matrix[:3, 3] - truth[:3, 3])
    assert errors["calibrated"] < 1.0 < 5 * errors["calibrated"] < errors["ignored"]
