"""Forward and inverse kinematics of an arm from its URDF, with SAPIEN's bundled Pinocchio (no placo).

Only the kinematic tree is read (``pinocchio.buildModelFromXML``): meshes need not be present, and no SAPIEN
scene or render device is created. Poses are 4x4 transforms of the tool link in the URDF's root (the robot's
base) frame, in metres.

Two IK solvers: :meth:`ArmKinematics.inverse` (SAPIEN's CLIK: the full 6-D pose, no joint limits) and
:meth:`ArmKinematics.inverse_weighted` (damped least squares with position and orientation weights, within
the URDF's joint limits; optionally position first, orientation in its null space), which a 5-DoF arm
needs: it cannot reach every 6-D pose, and the contact point matters more than the last degree of rotation.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sapien
from numpy.typing import ArrayLike, NDArray
from sapien.wrapper.pinocchio_model import PinocchioModel
from scipy.spatial.transform import Rotation


class KinematicsError(ValueError):
    """A URDF that does not fit the recording (joint or link names), with the flag that fixes it."""


def urdf_joint_names(urdf: str) -> list[str]:
    """The names of the URDF's movable (not fixed) joints, in file order."""
    joints = re.findall(r"<joint\s+[^>]*>", urdf)
    names = []
    for tag in joints:
        name = re.search(r'name\s*=\s*"([^"]+)"', tag)
        kind = re.search(r'type\s*=\s*"([^"]+)"', tag)
        if name and kind and kind.group(1) not in ("fixed", "floating"):
            names.append(name.group(1))
    return names


def urdf_joint_limits(urdf: str) -> dict[str, tuple[float, float]]:
    """Lower and upper limits (radians or metres) of the URDF's movable joints; ``continuous``: +-inf."""
    limits: dict[str, tuple[float, float]] = {}
    for joint in ET.fromstring(urdf).findall("joint"):  # direct children: not a <transmission>'s joints
        kind, name = joint.get("type"), joint.get("name")
        if name is None or kind in ("fixed", "floating", None):
            continue
        limit = joint.find("limit")
        if kind == "continuous" or limit is None or limit.get("lower") is None:
            limits[name] = (-np.inf, np.inf)
        else:
            limits[name] = (float(limit.get("lower", "0")), float(limit.get("upper", "0")))
    return limits


def rotation_error_deg(reached: ArrayLike, target: ArrayLike) -> float:
    """The angle (degrees) of the rotation between two 3x3 rotations (or the rotation parts of 4x4 poses)."""
    a = np.asarray(reached, dtype=np.float64)[:3, :3]
    b = np.asarray(target, dtype=np.float64)[:3, :3]
    # Not arccos((trace - 1) / 2): SAPIEN's poses are float32, and arccos near 1 turns their rounding into
    # ~0.04 deg; the rotation vector's norm stays exact near zero.
    return float(np.degrees(Rotation.from_matrix(a.T @ b).magnitude()))


def urdf_link_names(urdf: str) -> list[str]:
    """The names of the URDF's links, in file order."""
    return re.findall(r'<link\s+[^>]*name\s*=\s*"([^"]+)"', urdf)


@dataclass(frozen=True)
class IKResult:
    """An inverse-kinematics answer.

    Attributes:
        joints: the joint angles (radians), in the arm's joint order.
        converged: whether the solver met its tolerance.
        position_error: distance from the reached tool position to the target (metres).
        rotation_error_deg: angle between the reached and the target tool orientation (degrees).
    """

    joints: NDArray[np.float64]
    converged: bool
    position_error: float
    rotation_error_deg: float


class ArmKinematics:
    """FK / IK of one serial arm.

    Args:
        urdf_path: the arm's URDF.
        joint_names: the URDF joints, in the order joint vectors use (the recording's motor order); movable
            URDF joints not in it (a gripper's fingers, say) are held at zero.
        tool_link: the link whose pose is the end effector (for the SO-101: ``gripper_frame_link``).

    Raises:
        FileNotFoundError: if the URDF does not exist.
        KinematicsError: if a joint or the tool link is not in the URDF; the message lists both sides and
            names
            ``--joint_map`` / ``--tool_link``.
    """

    def __init__(self, urdf_path: str | Path, joint_names: list[str], tool_link: str):
        self.urdf_path = Path(urdf_path)
        if not self.urdf_path.is_file():
            raise FileNotFoundError(f"URDF {self.urdf_path} does not exist (--urdf).")
        urdf = self.urdf_path.read_text()
        urdf_joints = urdf_joint_names(urdf)
        unknown = [name for name in joint_names if name not in urdf_joints]
        if unknown or len(set(joint_names)) != len(joint_names):
            raise KinematicsError(
                f"The recording's joints {joint_names} do not match the URDF's movable joints "
                f"{urdf_joints} of "
                f"{self.urdf_path}: not in the URDF {unknown}. Map the recording's "
                'motor names onto the URDF\'s with --joint_map=\'{"motor": "urdf_joint", ...}\', or pass the '
                "URDF of this arm (--urdf)."
            )
        links = urdf_link_names(urdf)
        if tool_link not in links:
            raise KinematicsError(
                f"The URDF {self.urdf_path} has no link {tool_link!r} (--tool_link); its links: {links}."
            )
        self.joint_names = list(joint_names)
        self.held_joints = [name for name in urdf_joints if name not in joint_names]
        self.tool_link = tool_link
        all_limits = urdf_joint_limits(urdf)
        self.limits = np.array([all_limits.get(name, (-np.inf, np.inf)) for name in self.joint_names])
        """``(dof, 2)`` lower and upper limits of :attr:`joint_names` (radians), from the URDF."""
        self._model = PinocchioModel(urdf, np.array([0.0, 0.0, -9.81]))
        self._model.set_joint_order(self.joint_names + self.held_joints)
        self._model.set_link_order([tool_link])
        self.moves_tool = self._joints_moving_the_tool()
        """Per joint, whether it moves the tool link (a gripper's finger joint does not)."""

    @property
    def dof(self) -> int:
        """The number of joints a joint vector holds."""
        return len(self.joint_names)

    def forward(self, joints: ArrayLike) -> NDArray[np.float64]:
        """The tool's pose(s) in the base frame: ``(..., 4, 4)`` for joints ``(..., dof)`` in radians."""
        joints = np.asarray(joints, dtype=np.float64)
        if joints.shape[-1] != self.dof:
            raise ValueError(f"Expected {self.dof} joints {self.joint_names}, got shape {joints.shape}.")
        flat = joints.reshape(-1, self.dof)
        out = np.empty((len(flat), 4, 4))
        held = np.zeros(len(self.held_joints))
        for i, q in enumerate(flat):
            self._model.compute_forward_kinematics(np.concatenate([q, held]))
            out[i] = self._model.get_link_pose(0).to_transformation_matrix()
        return out.reshape(*joints.shape[:-1], 4, 4)

    def inverse(
        self,
        target: ArrayLike,
        initial: ArrayLike,
        active: ArrayLike | None = None,
        max_iterations: int = 1000,
    ) -> IKResult:
        """Joints that bring the tool to ``target`` (4x4, base frame), starting from ``initial``.

        Args:
            target: the tool pose wanted.
            initial: the joints to start from (the arm's current joints: the nearest solution is found).
            active: a mask of the joints IK may move (default: all); a gripper joint is usually off.
            max_iterations: the solver's iteration limit.

        Returns:
            The answer with its residual: a 5-DoF arm cannot reach every 6-DoF pose, and the residual says
                by how
            much it missed.
        """
        target = np.asarray(target, dtype=np.float64)
        initial = np.asarray(initial, dtype=np.float64)
        mask = np.ones(self.dof, dtype=np.int32) if active is None else np.asarray(active, dtype=np.int32)
        held = np.zeros(len(self.held_joints))
        joints, converged, _ = self._model.compute_inverse_kinematics(
            0,
            sapien.Pose(target),
            initial_qpos=np.concatenate([initial, held]),
            active_qmask=np.concatenate([mask, held.astype(np.int32)]),
            max_iterations=max_iterations,
        )
        joints = np.asarray(joints, dtype=np.float64)[: self.dof]
        return self._result(joints, target, bool(converged))

    def _result(self, joints: NDArray[np.float64], target: NDArray[np.float64], converged: bool) -> IKResult:
        reached = self.forward(joints)
        position_error = float(np.linalg.norm(reached[:3, 3] - target[:3, 3]))
        return IKResult(joints, converged, position_error, rotation_error_deg(reached, target))

    def jacobian(self, joints: ArrayLike) -> NDArray[np.float64]:
        """The tool's ``(6, dof)`` base-frame Jacobian: rows linear velocity of its origin, then angular.

        Args:
            joints: the joint angles (radians).
        """
        q = np.asarray(joints, dtype=np.float64)
        full = np.concatenate([q, np.zeros(len(self.held_joints))])
        local = np.asarray(self._model.compute_single_link_local_jacobian(full, 0), dtype=np.float64)
        rotation = self.forward(q)[:3, :3]
        return np.vstack([rotation @ local[:3, : self.dof], rotation @ local[3:, : self.dof]])

    def _joints_moving_the_tool(self) -> NDArray[np.bool_]:
        rng = np.random.default_rng(0)
        lo = np.where(np.isfinite(self.limits[:, 0]), self.limits[:, 0], -np.pi)
        hi = np.where(np.isfinite(self.limits[:, 1]), self.limits[:, 1], np.pi)
        samples = [np.zeros(self.dof)] + [rng.uniform(lo, hi) for _ in range(3)]
        return np.any([np.abs(self.jacobian(q)).max(axis=0) > 1e-9 for q in samples], axis=0)

    def inverse_weighted(
        self,
        target: ArrayLike,
        initial: ArrayLike,
        position_weight: float = 1.0,
        orientation_weight: float = 0.01,
        *,
        position_priority: bool = False,
        active: ArrayLike | None = None,
        max_iterations: int = 300,
        damping: float = 1e-4,
        max_step_rad: float = 0.2,
    ) -> IKResult:
        """Damped least-squares IK with position and orientation weights, within the URDF's joint limits.

        Each iteration linearizes the tool pose (the base-frame Jacobian) and takes the step that minimizes
        ``position_weight * |e_p|^2 + orientation_weight * |e_r|^2`` (``e_p`` in metres, ``e_r`` the rotation
        vector of the remaining rotation, in radians), as placo's soft frame task in LeRobot's
        ``RobotKinematics`` does, until the step vanishes. Joints at a limit that the step would push further
        are held; joints that do not move the tool (a gripper) are left as they are.

        With ``position_priority`` the position comes first: the step reaches the position (weighted by
        ``position_weight`` alone) and matches the orientation only within the null space of the position
        task, so a 5-DoF arm reaches any reachable point exactly and turns the tool as close to the target
        orientation as the remaining joints allow; ``orientation_weight`` then only says whether the
        orientation is pursued at all (0: position only).

        Args:
            target: the tool pose wanted (4x4, base frame).
            initial: the joints to start from (radians; the arm's current joints: the nearest solution).
            position_weight: weight of the squared position error (per m^2).
            orientation_weight: weight of the squared orientation error (per rad^2).
            position_priority: position first, orientation in its null space (see above).
            active: a mask of the joints IK may move (default: every joint that moves the tool).
            max_iterations: the iteration limit.
            damping: the damping added to the normal equations (regularizes singular configurations).
            max_step_rad: the largest joint change of one iteration.

        Returns:
            The joints and their residual; ``converged`` says the iteration settled (its step vanished) within
            ``max_iterations``: for a pose the arm cannot reach, the residual says by how much it missed.
        """
        target = np.asarray(target, dtype=np.float64)
        q = np.asarray(initial, dtype=np.float64).copy()
        mask = self.moves_tool.copy()
        if active is not None:
            mask &= np.asarray(active, dtype=bool)
        q[mask] = np.clip(q[mask], self.limits[mask, 0], self.limits[mask, 1])
        weights = np.array([position_weight] * 3 + [orientation_weight] * 3, dtype=np.float64)
        q, converged = self._iterate(q, target, mask, weights, position_priority, max_iterations, damping,
                                     max_step_rad)  # fmt: skip
        if position_priority and orientation_weight > 0:
            # The orientation's null-space steps can leave a millimetre behind (second order): polish the
            # position alone, which barely turns the tool.
            weights[3:] = 0.0
            q, converged = self._iterate(q, target, mask, weights, True, 50, damping, max_step_rad)
        return self._result(q, target, converged)

    def _iterate(
        self,
        q: NDArray[np.float64],
        target: NDArray[np.float64],
        mask: NDArray[np.bool_],
        weights: NDArray[np.float64],
        position_priority: bool,
        max_iterations: int,
        damping: float,
        max_step_rad: float,
    ) -> tuple[NDArray[np.float64], bool]:
        """Damped least-squares iterations from ``q`` until the step vanishes: ``(joints, settled)``."""
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        for _ in range(max_iterations):
            pose = self.forward(q)
            error = np.concatenate(
                [
                    target[:3, 3] - pose[:3, 3],
                    Rotation.from_matrix(target[:3, :3] @ pose[:3, :3].T).as_rotvec(),
                ]
            )
            jac = self.jacobian(q)
            jac[:, ~mask] = 0.0
            step = self._step(jac, error, weights, position_priority, damping)
            blocked = mask & (((q <= lo + 1e-9) & (step < 0)) | ((q >= hi - 1e-9) & (step > 0)))
            if blocked.any():  # hold the joints at a limit that the step would push further
                jac[:, blocked] = 0.0
                step = self._step(jac, error, weights, position_priority, damping)
            largest = float(np.abs(step).max())
            if largest > max_step_rad:
                step *= max_step_rad / largest
            new_q = q.copy()
            new_q[mask] = np.clip(q[mask] + step[mask], lo[mask], hi[mask])
            moved = float(np.abs(new_q - q).max())
            q = new_q
            if moved < 1e-6:
                return q, True
        return q, False

    @staticmethod
    def _step(
        jac: NDArray[np.float64],
        error: NDArray[np.float64],
        weights: NDArray[np.float64],
        position_priority: bool,
        damping: float,
    ) -> NDArray[np.float64]:
        """One damped least-squares step (weighted, or position first and orientation in its null space)."""
        dof = jac.shape[1]
        if not position_priority:
            normal = jac.T @ (weights[:, None] * jac) + damping * np.eye(dof)
            return np.linalg.solve(normal, jac.T @ (weights * error))
        jp, jr = jac[:3], jac[3:]
        u, sigma, vt = np.linalg.svd(jp)
        step = vt[: len(sigma)].T @ (sigma / (sigma**2 + damping) * (u.T @ error[:3]))
        if weights[3] <= 0:
            return step
        rank = int(np.sum(sigma > 1e-6))
        null = vt[rank:].T  # an orthonormal basis of the moves that leave the position alone
        if null.shape[1] == 0:
            return step
        # The orientation within that null space, strongly damped: a direction it barely controls (the 5-DoF
        # arm's missing rotation) gets no large step.
        jr_null = jr @ null
        rhs = error[3:] - jr @ step
        secondary = np.linalg.solve(jr_null.T @ jr_null + 1e-2 * np.eye(null.shape[1]), jr_null.T @ rhs)
        return step + 0.5 * (null @ secondary)
