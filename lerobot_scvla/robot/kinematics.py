"""Forward and inverse kinematics of an arm from its URDF, with SAPIEN's bundled Pinocchio (no placo).

Only the kinematic tree is read (``pinocchio.buildModelFromXML``): meshes need not be present, and no SAPIEN
scene or render device is created. Poses are 4x4 transforms of the tool link in the URDF's root (the robot's
base) frame, in metres.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sapien
from numpy.typing import ArrayLike, NDArray
from sapien.wrapper.pinocchio_model import PinocchioModel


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
        self._model = PinocchioModel(urdf, np.array([0.0, 0.0, -9.81]))
        self._model.set_joint_order(self.joint_names + self.held_joints)
        self._model.set_link_order([tool_link])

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
        reached = self.forward(joints)
        position_error = float(np.linalg.norm(reached[:3, 3] - target[:3, 3]))
        cos = (np.trace(reached[:3, :3].T @ target[:3, :3]) - 1.0) / 2.0
        rotation_error = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
        return IKResult(joints, bool(converged), position_error, rotation_error)
