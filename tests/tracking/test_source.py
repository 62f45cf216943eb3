"""Frames are stamped at capture, and streamed poses carry those stamps."""

import numpy as np

from teleweld.tracking import (
    MarkerTracker,
    camera_frames,
    render_marker,
    stream_poses,
    welder_scene,
)
from teleweld.wire import decode_pose


class FakeCamera:
    """grab() captures (the clock advances by the exposure); retrieve() decodes slowly."""

    def __init__(self, images, clock):
        self.images, self.clock, self.released = list(images), clock, False

    def grab(self):
        if not self.images:
            return False
        self.clock.now += 0.020  # the next frame is captured 20 ms later
        return True

    def retrieve(self):
        self.clock.now += 0.007  # decoding takes 7 ms: must not shift the stamp
        return True, self.images.pop(0)

    def release(self):
        self.released = True


class Clock:
    now = 100.0

    def __call__(self):
        return self.now


def test_camera_frames_are_stamped_after_grab_before_decoding():
    clock = Clock()
    camera = FakeCamera([np.zeros((4, 4), np.uint8)] * 3, clock)
    stamps = [t for t, _ in camera_frames(camera, clock)]
    # Capture k happens at 100 + 0.020 (k + 1) + 0.007 k: the stamp excludes its own decode.
    np.testing.assert_allclose(stamps, [100.020, 100.047, 100.074])
    assert camera.released


def test_stream_sends_only_accepted_poses_with_their_capture_times():
    scene = welder_scene(640, 480)
    tracker = MarkerTracker(scene.calibration)
    seen = render_marker(scene, scene.camera_from_marker([150, 0, 0, 0, 15, 0]))
    empty = render_marker(scene, None)
    frames = [(1.00, seen), (1.02, empty), (1.04, seen)]
    sent = []
    run = stream_poses(frames, tracker, sent.append)
    assert run.sent == 2 and run.report.counts == {"ok": 2, "no-marker": 1}
    decoded = [decode_pose(d) for d in sent]
    assert [(m.seq, m.t) for m in decoded] == [(0, 1.00), (2, 1.04)]
    assert np.isnan(run.poses[1]).all() and np.isfinite(run.poses[[0, 2]]).all()
