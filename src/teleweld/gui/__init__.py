"""The operator GUI: a browser page fed by the service's telemetry (docs/wire-formats.md).

The GUI server receives ``telemetry`` over UDP (an asyncio DatagramProtocol, so the event
loop never blocks), decimates the 250 Hz stream to about 30 frames per second on the
service's clock while keeping every event and alarm (:class:`FrameDecimator`), and fans the
frames out over websockets with one merging mailbox per page (:class:`ClientChannel`), so a
slow browser never backs anything up. The page shows the y-z path of hand and robot, y and z
over time (uPlot), the state in the colours of :data:`teleweld.session.STATE_COLOURS`, the
last extrapolation's summary and any refusal, the input box with an edge warning (colour
and sound) and the alarms (:class:`AlarmPanel`: one row per active condition, acknowledged
for every page, history apart, routine clamps counted). It sends the footswitch (space
bar, button, or a USB footswitch that types a key) as ``footswitch`` datagrams (over the
service's page channel, a Unix socket only this user reaches, when the request is this
user's browser's or gave the access token: ``teleweld.gui._peer``) and a pen,
touch or mouse on the box canvas as
``pose`` datagrams (:class:`PoseSwitch`). Same origin only (:class:`PageGuard`): Host on
every request, Origin and the page's per-start token on ``/ws`` and ``/api/``, JSON-only
POSTs, an access token for a page on the network; telemetry only from the service. With
the webcam tracker as the input (:class:`CameraFeed`), the page also shows the camera's
view with the marker outline, behind the same guard.
"""

from teleweld.gui._alarms import ROUTINE_ALARMS, AlarmPanel, AlarmRow
from teleweld.gui._app import STATIC_DIR, GuiServer, create_app
from teleweld.gui._camera import CameraFeed, add_camera_routes
from teleweld.gui._frames import STATES, ClientChannel, FrameDecimator, frame_point
from teleweld.gui._guard import TOKEN_HEADER, PageGuard
from teleweld.gui._hub import (
    POSE_SOURCES,
    FootswitchSender,
    GuiConfig,
    PoseSwitch,
    TelemetryHub,
    fit_summary,
    pen_pose,
)
from teleweld.gui._record import (
    RecordedSession,
    TelemetryRecorder,
    operator_alarms,
    session_from_telemetry,
)
from teleweld.gui._seam import SeamOverview

__all__ = [
    "POSE_SOURCES",
    "ROUTINE_ALARMS",
    "STATES",
    "STATIC_DIR",
    "TOKEN_HEADER",
    "AlarmPanel",
    "AlarmRow",
    "CameraFeed",
    "ClientChannel",
    "FootswitchSender",
    "FrameDecimator",
    "GuiConfig",
    "GuiServer",
    "PageGuard",
    "PoseSwitch",
    "RecordedSession",
    "SeamOverview",
    "TelemetryHub",
    "TelemetryRecorder",
    "add_camera_routes",
    "create_app",
    "fit_summary",
    "frame_point",
    "operator_alarms",
    "pen_pose",
    "session_from_telemetry",
]
