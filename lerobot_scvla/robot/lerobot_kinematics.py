"""LeRobot's ``RobotKinematics`` interface on SAPIEN's bundled Pinocchio: no placo.

LeRobot's end-effector processors (``EEBoundsAndSafety``, ``InverseKinematicsEEToJoints``,
``ForwardKinematicsJointsToEEObservation`` in ``lerobot.robots.so_follower.robot_kinematic_processor``) take
a ``kinematics`` object with two methods, ``forward_kinematics(joint_pos_deg)`` and
``inverse_kinematics(current_joint_pos, desired_ee_pose, position_weight, orientation_weight)``, in degrees.
LeRobot's own implementation needs placo, which is not a dependency here; :class:`PinocchioRobotKinematics`
has the same constructor arguments, methods, units and ``joint_names``, and is a subclass of LeRobot's class,
so it drops into those processors as it is.

Differences from placo's, on purpose:

* ``inverse_kinematics`` solves to convergence (placo takes one QP step per call), within the URDF's joint
  limits, from the current joints (and, if that misses the position by more than
  ``retry_position_tolerance_m``, from a few more seeds; the nearest good answer wins).
* ``position_priority=True`` (the default) reaches the position first and matches the orientation in the
  null space of the position task: a 5-DoF arm (the SO-101) then reaches any reachable contact point exactly
  and turns the tool as well as its wrist allows. ``False`` is placo's soft weighting (``orientation_weight``
  per rad^2 against ``position_weight`` per m^2), which at LeRobot's 0.01 leaves a centimetre of position
  error when the orientation is out of reach (SO-101, a 30 deg yaw error: 7-10 mm median).
* :attr:`last_result` keeps the last solve's residual (position in m, rotation in degrees), for reports.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from lerobot.model.kinematics import RobotKinematics
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.robot import so101
from lerobot_scvla.robot.kinematics import ArmKinematics, IKResult, urdf_joint_names

SO101_SEEDS_DEG = ((0.0, -60.0, 60.0, 50.0, 0.0), (0.0, -30.0, 30.0, 60.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0))
"""Extra starting joints (degrees, the SO-101's arm joints) when the current joints lead IK astray."""


class PinocchioRobotKinematics(RobotKinematics):
    """Forward and inverse kinematics of a URDF in LeRobot's units (degrees), without placo.

    Args:
        urdf_path: the robot's URDF.
        target_frame_name: the end-effector link (the SO-101's ``gripper_frame_link``).
        joint_names: the joints a joint vector holds, in order; None: the URDF's movable joints in file
            order (as LeRobot's; pass the robot's motor names instead, the gripper last, so the order is
            the one ``InverseKinematicsEEToJoints`` reads the observation in).
        position_priority: position first, orientation in its null space (see the module docstring);
            False: placo's weighted trade-off.
        seeds_deg: extra starting joints (one row per seed, ``len(joint_names)`` or fewer values, the rest
            zero) tried when the current joints miss the position.
        retry_position_tolerance_m: a position residual above which the seeds are tried.
        max_iterations: the solver's iteration limit per start.

    Raises:
        FileNotFoundError / KinematicsError: for a missing URDF, or joints or a link the URDF does not have.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        target_frame_name: str = so101.TOOL_LINK,
        joint_names: list[str] | None = None,
        *,
        position_priority: bool = True,
        seeds_deg: ArrayLike | None = None,
        retry_position_tolerance_m: float = 1e-3,
        max_iterations: int = 300,
    ) -> None:
        # LeRobot's __init__ builds placo's solver: not called.
        urdf_path = Path(urdf_path)
        if joint_names is None and urdf_path.is_file():
            joint_names = urdf_joint_names(urdf_path.read_text())
        self.arm = ArmKinematics(urdf_path, list(joint_names or []), target_frame_name)
        self.urdf_path = urdf_path
        self.target_frame_name = target_frame_name
        self.joint_names = list(self.arm.joint_names)
        self.position_priority = position_priority
        self.retry_position_tolerance_m = retry_position_tolerance_m
        self.max_iterations = max_iterations
        seeds = np.zeros((0, self.arm.dof))
        if seeds_deg is not None:
            rows = np.atleast_2d(np.asarray(seeds_deg, dtype=np.float64))
            seeds = np.zeros((len(rows), self.arm.dof))
            width = min(rows.shape[1], self.arm.dof)
            seeds[:, :width] = np.deg2rad(rows[:, :width])
        self.seeds = seeds
        """Extra starting joints (radians), one row per seed."""
        self.last_result: IKResult | None = None
        """The last :meth:`inverse_kinematics` answer (joints in radians, its residual)."""

    @classmethod
    def so101(cls, **kwargs: object) -> PinocchioRobotKinematics:
        """The SO-101 of LeRobot's ``degrees`` (the "new calibration" URDF) and :data:`SO101_SEEDS_DEG`.

        Its five arm joints (the gripper does not move the tool frame) and the tool frame between the
        fingertips.
        """
        kwargs.setdefault("seeds_deg", SO101_SEEDS_DEG)
        return cls(so101.urdf_path("new"), so101.TOOL_LINK, list(so101.ARM_JOINTS), **kwargs)  # type: ignore[arg-type]

    def _radians(self, joint_pos_deg: ArrayLike) -> NDArray[np.float64]:
        values = np.asarray(joint_pos_deg, dtype=np.float64).reshape(-1)
        if len(values) < self.arm.dof:
            raise ValueError(
                f"Expected at least {self.arm.dof} joint values {self.joint_names} (degrees), "
                f"got {len(values)}."
            )
        return np.deg2rad(values[: self.arm.dof])

    def forward_kinematics(self, joint_pos_deg: np.ndarray) -> np.ndarray:
        """The end effector's 4x4 pose in the base frame at ``joint_pos_deg`` (degrees; extras ignored)."""
        return self.arm.forward(self._radians(joint_pos_deg))

    def inverse_kinematics(
        self,
        current_joint_pos: np.ndarray,
        desired_ee_pose: np.ndarray,
        position_weight: float = 1.0,
        orientation_weight: float = 0.01,
    ) -> np.ndarray:
        """Joints (degrees) that bring the end effector to ``desired_ee_pose``, from the current ones.

        Args:
            current_joint_pos: the current joints (degrees); values past ``joint_names`` (a gripper) are
                returned as they are, as LeRobot's implementation does.
            desired_ee_pose: the 4x4 target in the base frame.
            position_weight: weight of the position error.
            orientation_weight: weight of the orientation error (0: position only).

        Returns:
            The joints, the same length as ``current_joint_pos``. The residual is in :attr:`last_result`.
        """
        current = np.asarray(current_joint_pos, dtype=np.float64).reshape(-1)
        start = self._radians(current)
        target = np.asarray(desired_ee_pose, dtype=np.float64)
        best = self._solve(target, start, position_weight, orientation_weight)
        if best.position_error > self.retry_position_tolerance_m:
            for seed in self.seeds:
                candidate = self._solve(target, seed, position_weight, orientation_weight)
                if self._better(candidate, best, start):
                    best = candidate
        self.last_result = best
        out = current.copy()
        out[: self.arm.dof] = np.rad2deg(best.joints)
        return out

    def _solve(
        self, target: NDArray[np.float64], start: NDArray[np.float64], wp: float, wr: float
    ) -> IKResult:
        return self.arm.inverse_weighted(
            target,
            start,
            wp,
            wr,
            position_priority=self.position_priority,
            max_iterations=self.max_iterations,
        )

    @staticmethod
    def _better(candidate: IKResult, best: IKResult, start: NDArray[np.float64]) -> bool:
        """A clearly smaller position residual wins; within 0.1 mm and 1 deg, the joints nearer the start."""
        if candidate.position_error < best.position_error - 1e-4:
            return True
        if candidate.position_error > best.position_error + 1e-4:
            return False
        if abs(candidate.rotation_error_deg - best.rotation_error_deg) > 1.0:
            return candidate.rotation_error_deg < best.rotation_error_deg
        return float(np.abs(candidate.joints - start).sum()) < float(np.abs(best.joints - start).sum())
