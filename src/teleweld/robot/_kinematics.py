"""Kinematics of the paper's robot, the KUKA KR 6 R900 sixx (KR AGILUS), with pinocchio.

The model is a chain of six revolute joints written from the manufacturer's published
dimensions and axis data:

* Dimensions (mm): A1 axis to A2 axis height 400, A2 offset from A1 25, upper arm (A2 to A3)
  455, A3 to A4 axis offset 35, forearm (A3 to wrist point) 420, wrist point to flange 80
  -- KUKA Roboter GmbH, *KR AGILUS sixx, With W and C Variants, Specifications* (the
  dimension drawing of the KR 6 R900 sixx), the same values as ROS-Industrial's
  ``kuka_experimental/kuka_kr6_support/urdf/kr6r900sixx_macro.xacro``, whose joint axes
  and sign conventions (A1, A4 and A6 turn about the negative z, x, x axes, so the joint
  values equal the controller's A1..A6) and flange frame (``tool0`` = KUKA ``$FLANGE``)
  this module follows.
* Axis ranges (deg): A1 ±170, A2 -190..+45, A3 -120..+156, A4 ±185, A5 ±120, A6 ±350;
  speeds (deg/s, rated payload): 360, 300, 360, 381, 388, 615 -- the same specification;
  ROS-Industrial's package states that its limits are taken from it.
* The published maximum reach, 901.5 mm, is the horizontal distance from the A1 axis to
  the wrist point with the arm stretched: 25 + 455 + sqrt(420² + 35²) = 901.46 mm.

The robot's home (A1..A6 = 0, -90, 90, 0, 90, 0 deg) has the upper arm vertical, the
forearm horizontal and the flange pointing down. Cartesian poses are X Y Z (mm) and KUKA's
A B C (deg): the rotation is Rz(A)·Ry(B)·Rx(C), in the robot's root frame; the tool centre
point (TCP) is given as a KUKA ``$TOOL`` frame (X Y Z A B C relative to the flange).

Forward kinematics and the Jacobians come from pinocchio (``pin`` on PyPI); the inverse is
damped least squares on pinocchio's frame Jacobian (Wampler's / Nakamura's DLS):
``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` with ``e = log6(T(q)⁻¹ T_target)``. Failures are reported as a
robot would report them (:class:`IkStatus`): out of the workspace, a software limit switch,
or a singularity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
import pinocchio as pin

__all__ = [
    "KR6_R900_HOME",
    "KR6_R900_LINKS_MM",
    "KR6_R900_LOWER_DEG",
    "KR6_R900_SPEED_DEG_S",
    "KR6_R900_UPPER_DEG",
    "IkSolution",
    "IkStatus",
    "RobotKinematics",
    "kuka_angle_between",
    "kuka_pose_from_matrix",
    "matrix_from_kuka_pose",
]

KR6_R900_LINKS_MM: tuple[float, ...] = (400.0, 25.0, 455.0, 35.0, 420.0, 80.0)
"""A2 height, A2 offset, upper arm, A3-A4 offset, forearm, wrist point to flange (mm)."""

KR6_R900_LOWER_DEG: tuple[float, ...] = (-170.0, -190.0, -120.0, -185.0, -120.0, -350.0)
"""Software limit switches, negative side, A1..A6 (deg)."""

KR6_R900_UPPER_DEG: tuple[float, ...] = (170.0, 45.0, 156.0, 185.0, 120.0, 350.0)
"""Software limit switches, positive side, A1..A6 (deg)."""

KR6_R900_SPEED_DEG_S: tuple[float, ...] = (360.0, 300.0, 360.0, 381.0, 388.0, 615.0)
"""Maximum axis speeds A1..A6 (deg/s)."""

KR6_R900_HOME: tuple[float, ...] = (0.0, -90.0, 90.0, 0.0, 90.0, 0.0)
"""KUKA's home position A1..A6 (deg)."""

_AXES = tuple(f"A{i}" for i in range(1, 7))
_MAX_STEP_M = 0.05
_MAX_STEP_RAD = 0.5


def matrix_from_kuka_pose(pose: Sequence[float]) -> np.ndarray:
    """A 4×4 homogeneous transform (mm) from X Y Z (mm) A B C (deg), R = Rz(A)·Ry(B)·Rx(C).

    Parameters
    ----------
    pose : sequence of 6 floats
        X, Y, Z in mm, A, B, C in deg (KUKA's convention).

    Returns
    -------
    ndarray, shape (4, 4)
        The transform.
    """
    values = np.asarray(pose, dtype=float)
    if values.shape != (6,) or not np.all(np.isfinite(values)):
        raise ValueError(f"pose must be 6 finite numbers X Y Z A B C, got {pose!r}")
    matrix = np.eye(4)
    matrix[:3, :3] = _rz(values[3]) @ _ry(values[4]) @ _rx(values[5])
    matrix[:3, 3] = values[:3]
    return matrix


def _rx(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def kuka_pose_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """X Y Z (mm) A B C (deg) from a 4×4 transform in mm (inverse of :func:`matrix_from_kuka_pose`).

    Parameters
    ----------
    matrix : ndarray, shape (4, 4)
        A homogeneous transform.

    Returns
    -------
    ndarray, shape (6,)
        The pose; A and C in [-180, 180], B in [-90, 90] (at B = ±90 deg, C = 0).
    """
    r = np.asarray(matrix, dtype=float)[:3, :3]
    cos_b = math.hypot(r[0, 0], r[1, 0])
    b = math.atan2(-r[2, 0], cos_b)
    if cos_b > 1e-9:
        a = math.atan2(r[1, 0], r[0, 0])
        c = math.atan2(r[2, 1], r[2, 2])
    else:  # B = ±90 deg: only A ∓ C is defined; report it all in A, C = 0
        a = math.atan2(-r[0, 1], r[1, 1])
        c = 0.0
    abc = np.degrees([a, b, c]) + 0.0
    return np.concatenate([np.asarray(matrix, dtype=float)[:3, 3], abc])


def kuka_angle_between(first: Sequence[float], second: Sequence[float]) -> float:
    """The rotation (deg) that turns orientation ``first`` into ``second``, both KUKA A B C.

    The angle of ``R₁ᵀ R₂`` with ``R = Rz(A)·Ry(B)·Rx(C)``, from unit quaternions (pure
    Python, a few microseconds per call): 0 for the same orientation however its angles
    are written -- A = 179 and A = -179 deg are 2 deg apart, not 358, and at B = ±90 deg the
    A and C that trade off describe one orientation.

    Parameters
    ----------
    first, second : sequence of 3 floats
        A, B, C (deg).

    Returns
    -------
    float
        The angle in [0, 180] deg.
    """
    w1, x1, y1, z1 = _quaternion(*first)
    w2, x2, y2, z2 = _quaternion(*second)
    # r = conj(q1) · q2; its angle 2·atan2(|vector part|, |w|) is exact near 0 (acos is not)
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    y = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
    z = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
    return math.degrees(2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w)))


def _quaternion(a: float, b: float, c: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of Rz(a)·Ry(b)·Rx(c), angles in deg."""
    ha, hb, hc = math.radians(a) / 2.0, math.radians(b) / 2.0, math.radians(c) / 2.0
    ca, sa, cb, sb, cc, sc = (
        math.cos(ha),
        math.sin(ha),
        math.cos(hb),
        math.sin(hb),
        math.cos(hc),
        math.sin(hc),
    )
    return (
        cc * cb * ca + sc * sb * sa,
        sc * cb * ca - cc * sb * sa,
        cc * sb * ca + sc * cb * sa,
        cc * cb * sa - sc * sb * ca,
    )


class IkStatus(Enum):
    """The outcome of an inverse-kinematics request, named as a KUKA controller names it."""

    OK = "ok"
    WORKSPACE = "workspace"
    """The pose is out of reach (KUKA: *Workspace exceeded*)."""
    JOINT_LIMIT = "joint-limit"
    """The solution lies beyond a software limit switch (KUKA: *Software limit switch -A3*)."""
    SINGULAR = "singular"
    """The solution is at or too close to a singularity (wrist, elbow or overhead)."""


@dataclass(frozen=True)
class IkSolution:
    """An inverse-kinematics result.

    Attributes
    ----------
    status : IkStatus
        Whether the pose can be driven to.
    joints : ndarray, shape (6,)
        A1..A6 (deg): the solution, or the closest configuration found.
    message : str
        One line a robot operator would read ("Software limit switch +A5 (121.3 deg > 120
        deg)"); empty when ``status`` is OK.
    position_error : float
        Remaining distance to the target (mm).
    angle_error : float
        Remaining rotation to the target (deg).
    iterations : int
        Damped least-squares steps taken.
    matrix : ndarray, shape (4, 4), or None
        The TCP's transform (mm) at ``joints``: their forward kinematics, from the IK's
        last step (so a caller needs no second forward pass).
    """

    status: IkStatus
    joints: np.ndarray
    message: str
    position_error: float
    angle_error: float
    iterations: int
    matrix: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        """True if the pose can be driven to."""
        return self.status is IkStatus.OK


def _axis_joint(axis: Sequence[float]) -> pin.JointModel:
    return pin.JointModelRevoluteUnaligned(np.asarray(axis, dtype=float))


class RobotKinematics:
    """Forward and inverse kinematics of the KR 6 R900 sixx with a tool (TCP).

    Parameters
    ----------
    tool : sequence of 6 floats
        The TCP relative to the flange, X Y Z (mm) A B C (deg) like KUKA's ``$TOOL``
        (default the flange itself).
    singular_margin_deg : float
        A solution with |A5|, or the elbow's distance from the stretched arm, below this
        angle is refused as singular (> 0, default 2 deg).
    overhead_margin_mm : float
        A solution whose wrist point is closer than this to the A1 axis is refused as the
        overhead singularity (> 0, default 10 mm).

    Examples
    --------
    >>> robot = RobotKinematics()
    >>> [round(v, 3) for v in robot.forward([0, -90, 90, 0, 90, 0])[:3]]
    [445.0, 0.0, 810.0]
    """

    def __init__(
        self,
        tool: Sequence[float] = (0.0,) * 6,
        *,
        singular_margin_deg: float = 2.0,
        overhead_margin_mm: float = 10.0,
    ) -> None:
        if not (math.isfinite(singular_margin_deg) and singular_margin_deg > 0):
            raise ValueError(f"singular_margin_deg must be > 0, got {singular_margin_deg}")
        if not (math.isfinite(overhead_margin_mm) and overhead_margin_mm > 0):
            raise ValueError(f"overhead_margin_mm must be > 0, got {overhead_margin_mm}")
        self.tool = tuple(float(v) for v in tool)
        tool_matrix = matrix_from_kuka_pose(self.tool)
        self.singular_margin_deg = float(singular_margin_deg)
        self.overhead_margin_mm = float(overhead_margin_mm)
        self.lower = np.array(KR6_R900_LOWER_DEG)
        self.upper = np.array(KR6_R900_UPPER_DEG)
        self.speed = np.array(KR6_R900_SPEED_DEG_S)
        h1, a2, l2, a3, l3, l4 = (v / 1000.0 for v in KR6_R900_LINKS_MM)
        self._forearm_angle = math.degrees(math.atan2(a3, l3))
        placements = [
            ((0, 0, -1), (0, 0, h1)),
            ((0, 1, 0), (a2, 0, 0)),
            ((0, 1, 0), (l2, 0, 0)),
            ((-1, 0, 0), (0, 0, a3)),
            ((0, 1, 0), (l3, 0, 0)),
            ((-1, 0, 0), (l4, 0, 0)),
        ]
        model = pin.Model()
        parent = 0
        for name, (axis, offset) in zip(_AXES, placements, strict=True):
            placement = pin.SE3(np.eye(3), np.array(offset, dtype=float))
            parent = model.addJoint(parent, _axis_joint(axis), placement, name)
        flange = pin.SE3(_ry(90.0), np.zeros(3))
        tool_se3 = pin.SE3(tool_matrix[:3, :3], tool_matrix[:3, 3] / 1000.0)
        self._flange_id = model.addFrame(
            pin.Frame("flange", parent, 0, flange, pin.FrameType.OP_FRAME)
        )
        self._tcp_id = model.addFrame(
            pin.Frame("tcp", parent, 0, flange * tool_se3, pin.FrameType.OP_FRAME)
        )
        self._wrist_joint = 5  # the A5 joint sits at the wrist point
        self.model = model
        self._data = model.createData()

    # -- forward ---------------------------------------------------------------------

    def _q(self, joints: Sequence[float]) -> np.ndarray:
        q = np.radians(np.asarray(joints, dtype=float))
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"joints must be 6 finite angles A1..A6 (deg), got {joints!r}")
        return q

    def _placement(self, q: np.ndarray) -> pin.SE3:
        pin.forwardKinematics(self.model, self._data, q)
        return pin.updateFramePlacement(self.model, self._data, self._tcp_id)

    def forward_matrix(self, joints: Sequence[float]) -> np.ndarray:
        """The TCP as a 4×4 transform (mm) in the root frame.

        Parameters
        ----------
        joints : sequence of 6 floats
            A1..A6 (deg).

        Returns
        -------
        ndarray, shape (4, 4)
            The transform, translation in mm.
        """
        placement = self._placement(self._q(joints))
        matrix = np.eye(4)
        matrix[:3, :3] = placement.rotation
        matrix[:3, 3] = placement.translation * 1000.0
        return matrix

    def forward(self, joints: Sequence[float]) -> np.ndarray:
        """The TCP pose X Y Z (mm) A B C (deg) at these joint angles.

        Parameters
        ----------
        joints : sequence of 6 floats
            A1..A6 (deg).

        Returns
        -------
        ndarray, shape (6,)
            The pose.
        """
        return kuka_pose_from_matrix(self.forward_matrix(joints))

    def wrist_point(self, joints: Sequence[float]) -> np.ndarray:
        """Where the A4, A5 and A6 axes meet, X Y Z (mm).

        Parameters
        ----------
        joints : sequence of 6 floats
            A1..A6 (deg).

        Returns
        -------
        ndarray, shape (3,)
            The wrist point.
        """
        pin.forwardKinematics(self.model, self._data, self._q(joints))
        return self._data.oMi[self._wrist_joint].translation * 1000.0

    def jacobian(self, joints: Sequence[float]) -> np.ndarray:
        """The TCP's geometric Jacobian in the root frame's axes.

        Parameters
        ----------
        joints : sequence of 6 floats
            A1..A6 (deg).

        Returns
        -------
        ndarray, shape (6, 6)
            Rows vx vy vz (m/rad) and wx wy wz (rad/rad); column i is joint A(i+1).
        """
        q = self._q(joints)
        pin.computeJointJacobians(self.model, self._data, q)
        pin.updateFramePlacements(self.model, self._data)
        return pin.getFrameJacobian(
            self.model, self._data, self._tcp_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )

    # -- inverse ---------------------------------------------------------------------

    def inverse(
        self,
        pose: Sequence[float],
        seed: Sequence[float] = KR6_R900_HOME,
        *,
        max_iterations: int = 200,
        tolerance_mm: float = 1e-4,
        tolerance_deg: float = 1e-4,
        damping: float = 1e-3,
    ) -> IkSolution:
        """Joint angles that put the TCP at ``pose``, found from ``seed``.

        Damped least squares (``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e``, ``e = log6(T(q)⁻¹ T_target)``
        in the TCP frame) converges to the solution nearest the seed, in the seed's
        configuration (arm, elbow and wrist flips never happen by themselves). The
        solution is then checked as a controller checks a motion: it must reach the pose,
        stay inside the software limit switches, and keep clear of singularities.

        Parameters
        ----------
        pose : sequence of 6 floats
            Target TCP pose X Y Z (mm) A B C (deg).
        seed : sequence of 6 floats
            Where to start (normally the current joint angles), A1..A6 (deg).
        max_iterations : int
            Largest number of steps.
        tolerance_mm, tolerance_deg : float
            When the pose counts as reached.
        damping : float
            λ, in the units of ``e`` (m and rad).

        Returns
        -------
        IkSolution
            The joint angles and whether the robot can drive there.
        """
        target_matrix = matrix_from_kuka_pose(pose)
        target = pin.SE3(target_matrix[:3, :3], target_matrix[:3, 3] / 1000.0)
        q = self._q(seed).copy()
        damp2 = damping**2
        eye = np.eye(6)
        position_error = angle_error = math.inf
        iterations = 0
        while True:
            current = self._placement(q)
            error = pin.log6(current.actInv(target)).vector
            position_error = float(np.linalg.norm(error[:3])) * 1000.0
            angle_error = math.degrees(float(np.linalg.norm(error[3:])))
            done = position_error <= tolerance_mm and angle_error <= tolerance_deg
            if done or iterations == max_iterations:
                break
            # Long steps are cut (5 cm, 0.5 rad) so that a far target is approached along
            # the way and the arm does not jump into another configuration.
            error[:3] *= min(1.0, _MAX_STEP_M / max(float(np.linalg.norm(error[:3])), 1e-12))
            error[3:] *= min(1.0, _MAX_STEP_RAD / max(float(np.linalg.norm(error[3:])), 1e-12))
            jac = pin.computeFrameJacobian(
                self.model, self._data, q, self._tcp_id, pin.ReferenceFrame.LOCAL
            )
            q = q + jac.T @ np.linalg.solve(jac @ jac.T + damp2 * eye, error)
            iterations += 1
        # The model's data now hold the forward kinematics of q (the loop's last step):
        # the TCP and the wrist point come from there, not from another forward pass.
        matrix = np.eye(4)
        matrix[:3, :3] = current.rotation
        matrix[:3, 3] = current.translation * 1000.0
        wrist = self._data.oMi[self._wrist_joint].translation * 1000.0
        joints = np.degrees(q)
        converged = position_error <= tolerance_mm * 10 and angle_error <= tolerance_deg * 10
        status, message = self._check(joints, converged, target_matrix, position_error, wrist)
        return IkSolution(status, joints, message, position_error, angle_error, iterations, matrix)

    def _check(
        self,
        joints: np.ndarray,
        converged: bool,
        target: np.ndarray,
        position_error: float,
        wrist: np.ndarray,
    ) -> tuple[IkStatus, str]:
        if not converged:
            wrist = target[:3, 3] - target[:3, :3] @ self._tcp_offset_from_wrist()
            extension = self.arm_extension(wrist)
            where = f"pose X={target[0, 3]:.1f} Y={target[1, 3]:.1f} Z={target[2, 3]:.1f} mm"
            if extension > self.arm_length() + 0.5:
                return IkStatus.WORKSPACE, (
                    f"Workspace exceeded: {where} is out of reach (wrist point "
                    f"{extension:.1f} mm from A2, the arm reaches {self.arm_length():.1f} mm)"
                )
            return IkStatus.WORKSPACE, (
                f"Workspace exceeded: no joint angles reach {where} from the current "
                f"configuration ({position_error:.1f} mm left)"
            )
        for axis, value, low, high in zip(_AXES, joints, self.lower, self.upper, strict=True):
            if value > high:
                return IkStatus.JOINT_LIMIT, (
                    f"Software limit switch +{axis} ({value:.1f} deg > {high:g} deg)"
                )
            if value < low:
                return IkStatus.JOINT_LIMIT, (
                    f"Software limit switch -{axis} ({value:.1f} deg < {low:g} deg)"
                )
        singular = self.singularity(joints, wrist=wrist)
        if singular:
            return IkStatus.SINGULAR, singular
        return IkStatus.OK, ""

    def _tcp_offset_from_wrist(self) -> np.ndarray:
        """The TCP's offset from the wrist point, in the TCP frame (mm)."""
        pose = self.forward_matrix(KR6_R900_HOME)
        wrist = self.wrist_point(KR6_R900_HOME)
        return pose[:3, :3].T @ (pose[:3, 3] - wrist)

    def arm_length(self) -> float:
        """The largest distance from the A2 axis to the wrist point (mm): arm stretched."""
        _, _, l2, a3, l3, _ = KR6_R900_LINKS_MM
        return l2 + math.hypot(a3, l3)

    def arm_extension(self, wrist: Sequence[float]) -> float:
        """Distance of a wrist point (mm) from the A2 axis in the arm's plane (mm)."""
        h1, a2 = KR6_R900_LINKS_MM[0], KR6_R900_LINKS_MM[1]
        x, y, z = (float(v) for v in wrist)
        return math.hypot(math.hypot(x, y) - a2, z - h1)

    def singularity(self, joints: Sequence[float], *, wrist: np.ndarray | None = None) -> str:
        """Which singularity these joint angles are at or near, as a message, or ``""``.

        Three kinds (KUKA's names): the wrist (A4 and A6 in line, A5 = 0), the elbow
        (arm stretched or folded, A3 where the forearm lines up with the upper arm), and
        overhead (the wrist point on the A1 axis).

        Parameters
        ----------
        joints : sequence of 6 floats
            A1..A6 (deg).
        wrist : ndarray, shape (3,), optional
            Their wrist point (mm), if already known (:meth:`wrist_point`).

        Returns
        -------
        str
            The message, empty if clear of all three by the configured margins.
        """
        values = np.asarray(joints, dtype=float)
        margin = self.singular_margin_deg
        if abs(values[4]) < margin:
            return f"Wrist axis singularity: A5 = {values[4]:.2f} deg (A4 and A6 in line)"
        # Forearm in line with the upper arm: A3 = atan(35 / 420) = 4.76 deg (stretched),
        # or that - 180 (folded back).
        stretched = self._forearm_angle
        off = (values[2] - stretched + 90.0) % 180.0 - 90.0
        if abs(off) < margin:
            return f"Elbow singularity: arm stretched (A3 = {values[2]:.2f} deg)"
        if wrist is None:
            wrist = self.wrist_point(values)
        if math.hypot(wrist[0], wrist[1]) < self.overhead_margin_mm:
            return (
                "Overhead singularity: wrist point "
                f"{math.hypot(wrist[0], wrist[1]):.1f} mm from the A1 axis"
            )
        return ""

    # -- report helpers ----------------------------------------------------------------

    def manipulability(self, joints: Sequence[float]) -> float:
        """Yoshikawa's manipulability sqrt(det(J Jᵀ)) of the TCP Jacobian (m and rad).

        Zero at a singularity; a session report takes the smallest value along a path.

        Parameters
        ----------
        joints : sequence of 6 floats
            A1..A6 (deg).

        Returns
        -------
        float
            The measure (>= 0).
        """
        jac = self.jacobian(joints)
        return float(math.sqrt(max(np.linalg.det(jac @ jac.T), 0.0)))

    def joint_limit_margin(self, joints: Sequence[float]) -> np.ndarray:
        """Distance of each joint to its nearer software limit switch (deg).

        Parameters
        ----------
        joints : sequence of 6 floats
            A1..A6 (deg).

        Returns
        -------
        ndarray, shape (6,)
            Negative where a joint is beyond its limit.
        """
        values = np.asarray(joints, dtype=float)
        return np.minimum(values - self.lower, self.upper - values)
