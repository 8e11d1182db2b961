"""The SAPIEN world: one Scene per process, an articulated object on a floor, a floating suction gripper.

:class:`SapienWorld` owns ONE SAPIEN Scene (with a camera and lights in render mode, or physics only) and
keeps it across scenes; :meth:`SapienWorld.load` rebuilds only the articulation. Use :func:`get_world` for the
process-wide instance.

The suction pull (the paper's "move backward along the gripper z-axis"): the gripper starts
``approach_backoff`` behind the pose's contact point and moves along its z-axis (``up``); the first surface
it meets (a PhysX ray query) is the part actually touched. If the cup's z-axis is within ``seal_angle_deg``
of that face's inward normal it seals: ``scene.create_drive(gripper, Pose(), link, rel_pose)`` with zero
linear limits welds the cup to the link (free to pivot, like a suction cup). The gripper, a body driven by a
compliant, force-limited velocity controller, then pulls back along ``-up`` for ``pull_time``. Revolute joints
are damped in proportion to their part's ``min_lever``, so pulls too close to the hinge turn the part too
little; success is a target-joint opening of more than 0.1 (m or rad).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.pose import angle_deg, camera_to_world, is_stop, orthonormalize
from lerobot_scvla.scenes import PROCEDURAL, SceneKey
from lerobot_scvla.sim.floor import FLOOR_HALF_EXTENT, FLOOR_THICKNESS, FloorSpec
from lerobot_scvla.sim.geometry import BASE_LINK, NO_LINK
from lerobot_scvla.sim.objects import Box, Cylinder, Primitive
from lerobot_scvla.sim.objects.mesh import SHARED_VISUAL, Mesh, unit_cylinder_obj
from lerobot_scvla.sim.rotations import frame_with_x, quat_from_matrix
from lerobot_scvla.sim.spec import FAR, FOVY_DEG, NEAR, SceneSpec, make_scene_spec
from lerobot_scvla.sim.suction import SuctionConfig

GRIPPER_LINK = -3
"""Segmentation value of the gripper's pixels."""

_PARK = np.array([0.0, 0.0, -100.0])
_DENSITY = 200.0


@dataclass(frozen=True)
class Observation:
    """One rendered view (the camera geometry follows the OpenCV contract of :mod:`lerobot_scvla.pose`).

    Attributes:
        rgb: ``(H, W, 3)`` uint8.
        depth: ``(H, W, 1)`` float32, distance along the camera's z axis; 0 where nothing was hit.
        intrinsics: ``(3, 3)`` float32.
        extrinsics: ``(3, 4)`` float32 world→camera ``[R | t]``.
        segmentation: ``(H, W)`` int32 link index: a part index, ``BASE_LINK`` (-1), ``NO_LINK`` (-2,
            background) or ``GRIPPER_LINK`` (-3). Privileged: for ``info`` and builders, never a policy input.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    intrinsics: NDArray[np.float32]
    extrinsics: NDArray[np.float32]
    segmentation: NDArray[np.int32]


@dataclass(frozen=True)
class AttemptResult:
    """What one executed pose did.

    Attributes:
        success: the target joint opened by more than the threshold (0.1).
        displacement: the target joint's change in the opening direction (m or rad; negative = closed).
        touched: the link the approach touched first: a part index, ``BASE_LINK`` (-1) or ``NO_LINK`` (-2).
        touched_name: that link's name (``base``, ``drawer_1``, ...) or ``None``.
        sealed: the suction cup sealed (and pulled).
        contact_world: ``(3,)`` where it touched (NaN if nothing).
        qpos: every part's joint value after the pull.
        stopped: the pose was the stop action: nothing was executed.
        seconds: wall time of the execution (ray query, weld, pull), without rendering.
        steps: physics steps of the pull (0 when nothing sealed).
        step_seconds: wall time of those steps alone (SAPIEN's own cost).
        end_state: the view after the pull, when asked for.
    """

    success: bool
    displacement: float
    touched: int
    touched_name: str | None
    sealed: bool
    contact_world: NDArray[np.float64]
    qpos: NDArray[np.float64]
    stopped: bool = False
    seconds: float = 0.0
    steps: int = 0
    step_seconds: float = 0.0
    end_state: Observation | None = field(default=None, repr=False)


_X_TO_AXIS = {0: np.eye(3), 1: frame_with_x([0.0, 1.0, 0.0]), 2: frame_with_x([0.0, 0.0, 1.0])}


class SapienWorld:
    """One SAPIEN Scene, reused for every scene of this process.

    Args:
        render: build a render system, a camera and lights (needs a Vulkan device); ``False`` is physics-only
            (``sapien.Scene([PhysxCpuSystem()])``, no visuals), enough for labels, execution and tests.
        image_size: square size or ``(width, height)`` of the camera.
        suction: the gripper's parameters.
        self_collision: let the object's parts collide with each other (off by default: the gripper has no
            collision shape either, so no contact is ever computed; ray queries still see every shape, and a
            part only ever moves alone, from a state where none overlaps).

    Raises:
        lerobot_scvla.render.device.NoRenderDeviceError: in render mode, when SAPIEN finds no Vulkan device.
    """

    def __init__(
        self,
        render: bool = False,
        image_size: int | tuple[int, int] = DEFAULT_IMAGE_SIZE,
        suction: SuctionConfig | None = None,
        self_collision: bool = False,
    ) -> None:
        import sapien

        self._sapien = sapien
        self.render_enabled = render
        self.image_size = (image_size, image_size) if isinstance(image_size, int) else tuple(image_size)
        self.suction = suction or SuctionConfig()
        self._groups = [1, 1, 0, 0] if self_collision else [1, 0, 0, 0]
        if render:
            from lerobot_scvla.render.device import check_render_available

            try:
                self.scene = sapien.Scene()
            except RuntimeError as exc:
                raise check_render_available(exc) from exc
        else:
            self.scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        self.scene.set_timestep(self.suction.timestep)
        self._build_gripper()
        self.camera: Any = None
        self._lights: list[Any] = []
        if render:
            w, h = self.image_size
            self.camera = self.scene.add_camera("front", w, h, np.radians(FOVY_DEG), NEAR, FAR)
            for _ in range(2):
                self._lights.append(self.scene.add_directional_light([0.0, 0.0, -1.0], [0.0, 0.0, 0.0]))
        self._articulation: Any = None
        self._links: list[Any] = []
        self._link_index: dict[int, int] = {}
        self._seg_lut: NDArray[np.int32] = np.full(1, NO_LINK, dtype=np.int32)
        self._weld: Any = None
        self._floor: Any = None
        self._spec: SceneSpec | None = None
        self._dirty = False

    # ----------------------------------------------------------------------------------------- building
    def _build_gripper(self) -> None:
        sapien = self._sapien
        b = self.scene.create_actor_builder()
        b.set_mass_and_inertia(1.0, sapien.Pose(), [0.01, 0.01, 0.01])
        if self.render_enabled:
            dark, grey = [0.15, 0.15, 0.17], [0.55, 0.55, 0.6]
            # Cup at the contact (the gripper's z points into the surface), a stem and a palm behind it.
            b.add_cylinder_visual(
                sapien.Pose([0, 0, -0.012], quat_from_matrix(_X_TO_AXIS[2])), 0.045, 0.012, dark
            )
            b.add_box_visual(sapien.Pose([0, 0, -0.15]), [0.018, 0.018, 0.13], grey)
            b.add_box_visual(sapien.Pose([0, 0, -0.3]), [0.09, 0.03, 0.03], grey)
        self.gripper = b.build(name="gripper")
        self._gripper_body = self.gripper.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        self._gripper_body.disable_gravity = True
        self._gripper_body.linear_damping = 0.0
        self._controller = self.scene.create_drive(None, sapien.Pose(), self.gripper, sapien.Pose())
        s = self.suction
        for ax in "xyz":
            getattr(self._controller, f"set_drive_property_{ax}")(0.0, 200.0, s.force_limit)
        self._controller.set_drive_property_slerp(50.0, 5.0, 1000.0)
        self._park_gripper()

    def _park_gripper(self) -> None:
        sapien = self._sapien
        park = sapien.Pose(_PARK)
        self._controller.pose_in_parent = park
        self._controller.set_drive_target(sapien.Pose())
        self._controller.set_drive_velocity_target([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.gripper.set_pose(park)
        self._gripper_body.set_linear_velocity([0.0, 0.0, 0.0])
        self._gripper_body.set_angular_velocity([0.0, 0.0, 0.0])

    def _add_primitive(self, builder: Any, prim: Primitive) -> None:
        sapien = self._sapien
        if isinstance(prim, Box):
            pose = sapien.Pose(prim.center)
            builder.add_box_collision(pose, prim.half_size, density=_DENSITY)
            if self.render_enabled:
                builder.add_box_visual(pose, prim.half_size, list(prim.colour))
        elif isinstance(prim, Cylinder):
            pose = sapien.Pose(prim.center, quat_from_matrix(_X_TO_AXIS[prim.axis]))
            # SAPIEN's own cylinder collision is a 32-gon prism, 0.48 % of the radius inside the labels' exact
            # cylinder; a 90-segment hull keeps PhysX within 0.06 % of it.
            r, hl = prim.radius, prim.half_length
            builder.add_convex_collision_from_file(unit_cylinder_obj(), pose, (hl, r, r), density=_DENSITY)
            if self.render_enabled:
                builder.add_cylinder_visual(pose, prim.radius, prim.half_length, list(prim.colour))
        elif isinstance(prim, Mesh):
            builder.add_convex_collision_from_file(prim.collision_file(), sapien.Pose(), density=_DENSITY)
            if self.render_enabled and prim.visual_file != SHARED_VISUAL:
                if prim.visual_file is not None:
                    t = prim.visual_transform
                    scale = float(np.cbrt(np.linalg.det(t[:3, :3])))
                    vpose = sapien.Pose(t[:3, 3], quat_from_matrix(t[:3, :3] / scale))
                    builder.add_visual_from_file(prim.visual_file, vpose, (scale, scale, scale))
                else:
                    hull = prim.collision_file()
                    builder.add_visual_from_file(hull, sapien.Pose(), material=list(prim.colour))
        else:  # pragma: no cover - the description only has these
            raise TypeError(f"Unknown primitive {type(prim).__name__}.")

    def load(self, key: SceneKey, assets: str = PROCEDURAL, split_file: str = "") -> SceneSpec:
        """Builds scene ``key`` (object, joint start, camera, lighting) and returns its spec.

        The Scene and camera are kept; only the articulation is rebuilt. ``assets`` is ``procedural`` or a
        folder of PartNet-Mobility objects, with ``split_file`` listing its splits' objects (see
        :func:`~lerobot_scvla.sim.spec.make_scene_spec`).
        """
        spec = make_scene_spec(key, self.image_size, self.suction, assets, split_file)
        self.load_spec(spec)
        return spec

    def load_spec(self, spec: SceneSpec) -> SceneSpec:
        """Builds an already drawn :class:`SceneSpec` and returns the spec in use.

        A spec drawn for another image size gets this world's camera size (same pose and field of view).
        """
        sapien = self._sapien
        if (spec.camera.width, spec.camera.height) != self.image_size:
            spec = _respec(spec, self.image_size)
        self._remove_weld()
        if self._articulation is not None:
            self.scene.remove_articulation(self._articulation)
            self._articulation = None
        ab = self.scene.create_articulation_builder()
        ab.set_initial_pose(sapien.Pose(q=quat_from_matrix(spec.object_rotation)))
        root = ab.create_link_builder()
        root.set_name("base")
        root.collision_groups = list(self._groups)
        for prim in spec.obj.base:
            self._add_primitive(root, prim)
        s = self.suction
        for part in spec.obj.parts:
            lb = ab.create_link_builder(root)
            lb.set_name(part.name)
            lb.set_joint_name(part.name)
            lb.collision_groups = list(self._groups)
            for prim in part.shapes:
                self._add_primitive(lb, prim)
            j = part.joint
            frame = sapien.Pose(j.origin, quat_from_matrix(frame_with_x(j.axis)))
            damping = s.damping_per_lever * part.min_lever if j.kind == "revolute" else s.prismatic_damping
            lb.set_joint_properties(j.kind, [[0.0, j.limit]], frame, frame, friction=0.0, damping=damping)
        art = ab.build(fix_root_link=True)
        links = list(art.get_links())
        for link in links:
            link.disable_gravity = True
        self._articulation = art
        self._links = links
        names = [lk.name for lk in links]
        expected = ["base", *[p.name for p in spec.obj.parts]]
        if names != expected:  # pragma: no cover - SAPIEN keeps build order
            raise RuntimeError(f"Link order {names} differs from the description's {expected}.")
        self._link_index = {lk.entity.per_scene_id: i - 1 for i, lk in enumerate(links)}
        self._spec = spec
        self._build_floor(spec.floor)
        if self.render_enabled:
            self._apply_view(spec)
            ids = [lk.entity.per_scene_id for lk in links] + [self.gripper.per_scene_id]
            lut = np.full(max(ids) + 1, NO_LINK, dtype=np.int32)
            for i, sid in enumerate(ids[:-1]):
                lut[sid] = i - 1
            lut[ids[-1]] = GRIPPER_LINK
            self._seg_lut = lut
        self._reset_state()
        return spec

    def _build_floor(self, floor: FloorSpec) -> None:
        """A static slab whose top is ``floor.height``: seen by the camera and the approach ray only."""
        sapien = self._sapien
        if self._floor is not None:
            self.scene.remove_entity(self._floor)
        half = [FLOOR_HALF_EXTENT, FLOOR_HALF_EXTENT, FLOOR_THICKNESS / 2.0]
        pose = sapien.Pose([0.0, 0.0, floor.height - FLOOR_THICKNESS / 2.0])
        b = self.scene.create_actor_builder()
        b.collision_groups = [0, 0, 0, 0]  # collides with nothing; ray queries still see it
        b.add_box_collision(pose, half)
        if self.render_enabled:
            material = sapien.render.RenderMaterial(base_color=[*floor.colour, 1.0], roughness=0.9)
            b.add_box_visual(pose, half, material)
        self._floor = b.build_static(name="floor")

    def _apply_view(self, spec: SceneSpec) -> None:
        sapien = self._sapien
        cam = spec.camera
        rot = cam.rotation  # rows: right, down, forward
        sapien_axes = np.stack([rot[2], -rot[0], -rot[1]], axis=1)  # x forward, y left, z up
        self.camera.set_local_pose(sapien.Pose(cam.position, quat_from_matrix(sapien_axes)))
        light = spec.lighting
        self.scene.set_ambient_light(list(light.ambient))
        for k, entity in enumerate(self._lights):
            if k < len(light.directions):
                entity.set_local_pose(sapien.Pose(q=quat_from_matrix(frame_with_x(light.directions[k]))))
                entity.set_color(list(light.colours[k]))
            else:
                entity.set_color([0.0, 0.0, 0.0])

    # ------------------------------------------------------------------------------------------ state
    @property
    def spec(self) -> SceneSpec:
        """The loaded scene.

        Raises:
            RuntimeError: before the first :meth:`load`.
        """
        if self._spec is None:
            raise RuntimeError("No scene is loaded: call SapienWorld.load(scene_key) first.")
        return self._spec

    @property
    def loaded_spec(self) -> SceneSpec | None:
        """The loaded scene, or ``None`` before the first :meth:`load`."""
        return self._spec

    @property
    def links(self) -> tuple[Any, ...]:
        """The object's SAPIEN links: the base first, then one per part (in ``spec.obj.parts`` order)."""
        return tuple(self._links)

    @property
    def qpos(self) -> NDArray[np.float64]:
        """Every part's current joint value (in ``spec.obj.parts`` order)."""
        return np.asarray(self._articulation.get_qpos(), dtype=np.float64)

    def _remove_weld(self) -> None:
        if self._weld is not None:
            self._weld.entity.remove_component(self._weld)
            self._weld = None

    def _reset_state(self) -> None:
        q0 = np.asarray(self.spec.qpos, dtype=np.float32)
        art = self._articulation
        zero = np.zeros_like(q0)
        art.set_qpos(q0)
        art.set_qvel(zero)
        self._park_gripper()
        self.scene.step()  # syncs PhysX's scene queries with the new link poses
        art.set_qpos(q0)
        art.set_qvel(zero)
        self._dirty = False

    def restore(self) -> None:
        """Back to the scene's initial state: joints at their start, gripper detached and parked."""
        self.spec  # noqa: B018 - raises before a load
        self._remove_weld()
        self._reset_state()

    # ---------------------------------------------------------------------------------------- rendering
    def render(self) -> Observation:
        """Renders the current state (initial view after load/restore, end state after execute).

        Raises:
            RuntimeError: in physics-only mode.
        """
        if not self.render_enabled:
            raise RuntimeError("This SapienWorld is physics-only (render=False): it cannot render.")
        cam = self.camera
        self.scene.update_render()
        cam.take_picture()
        rgba = cam.get_picture("Color")
        rgb = (np.clip(rgba[..., :3], 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        position = cam.get_picture("Position")
        depth = np.where(position[..., 3] < 1.0, -position[..., 2], 0.0).astype(np.float32)[..., None]
        seg_ids = cam.get_picture("Segmentation")[..., 1].astype(np.int64)
        seg = np.where(
            seg_ids < len(self._seg_lut), self._seg_lut[np.minimum(seg_ids, len(self._seg_lut) - 1)], NO_LINK
        )
        seg = np.where(seg_ids == 0, NO_LINK, seg).astype(np.int32)
        return Observation(
            rgb=rgb,
            depth=depth,
            intrinsics=self.spec.camera.intrinsics.astype(np.float32),
            extrinsics=self.spec.camera.extrinsics.astype(np.float32),
            segmentation=seg,
        )

    # ---------------------------------------------------------------------------------------- execution
    def execute(self, pose_cam: ArrayLike, render_end_state: bool = False) -> AttemptResult:
        """Executes a camera-frame (OpenCV) pose from the scene's initial state.

        The pose is orthonormalized (:func:`lerobot_scvla.pose.orthonormalize`); the stop pose is not executed
        (``stopped=True``). The world stays in the end state (render it, or ask for ``render_end_state``)
        until :meth:`restore` or the next :meth:`execute`, which restores first.
        """
        spec = self.spec
        pose = np.asarray(pose_cam, dtype=np.float64)
        q_init = np.asarray(spec.qpos, dtype=np.float64)
        if is_stop(pose):
            return AttemptResult(
                False, 0.0, NO_LINK, None, False, np.full(3, np.nan), q_init.copy(), stopped=True
            )
        if self._dirty:
            self.restore()
        t0 = time.perf_counter()
        sapien = self._sapien
        s = self.suction
        pw = camera_to_world(orthonormalize(pose), spec.camera.extrinsics)
        p, up, fwd = pw[0:3], pw[3:6], pw[6:9]
        origin = p - s.approach_backoff * up
        hit = self.scene.physx_system.raycast(
            origin.astype(np.float32), up.astype(np.float32), s.approach_backoff + s.approach_overshoot
        )
        touched, name, sealed = NO_LINK, None, False
        contact = np.full(3, np.nan)
        rot = np.stack([fwd, np.cross(up, fwd), up], axis=1)
        if hit is not None:
            touched = self._link_index.get(hit.component.entity.per_scene_id, NO_LINK)  # the floor: NO_LINK
            name = self._links[touched + 1].name if touched != NO_LINK else None
            contact = np.asarray(hit.position, dtype=np.float64)
            facing = angle_deg(up, -np.asarray(hit.normal, dtype=np.float64)) <= s.seal_angle_deg
            sealed = bool(touched != NO_LINK and facing)
        self._dirty = True
        steps, step_seconds = 0, 0.0
        if hit is None or not sealed:
            # Nothing to pull: the gripper ends where the approach stopped.
            stop = contact if hit is not None else p + s.approach_overshoot * up
            self.gripper.set_pose(sapien.Pose(stop, quat_from_matrix(rot)))
        else:
            link = self._links[touched + 1]
            gp = sapien.Pose(contact, quat_from_matrix(rot))
            self.gripper.set_pose(gp)
            self._gripper_body.set_linear_velocity([0.0, 0.0, 0.0])
            self._gripper_body.set_angular_velocity([0.0, 0.0, 0.0])
            self._controller.pose_in_parent = gp
            self._controller.set_drive_target(sapien.Pose())
            self._controller.set_drive_velocity_target([0.0, 0.0, -s.pull_speed], [0.0, 0.0, 0.0])
            weld = self.scene.create_drive(self.gripper, sapien.Pose(), link, link.entity_pose.inv() * gp)
            weld.set_limit_x(0.0, 0.0)
            weld.set_limit_y(0.0, 0.0)
            weld.set_limit_z(0.0, 0.0)
            self._weld = weld
            steps = round(s.pull_time / s.timestep)
            t_steps = time.perf_counter()
            for _ in range(steps):
                self.scene.step()
            step_seconds = time.perf_counter() - t_steps
            self._controller.set_drive_velocity_target([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
            self._gripper_body.set_linear_velocity([0.0, 0.0, 0.0])
        qpos = self.qpos
        disp = float(qpos[spec.target] - q_init[spec.target])
        seconds = time.perf_counter() - t0
        end = self.render() if render_end_state else None
        return AttemptResult(
            success=disp > s.success_threshold,
            displacement=disp,
            touched=touched,
            touched_name=name,
            sealed=sealed,
            contact_world=contact,
            qpos=qpos,
            seconds=seconds,
            steps=steps,
            step_seconds=step_seconds,
            end_state=end,
        )

    def close(self) -> None:
        """Drops the articulation and the floor (the Scene itself lives until the process ends)."""
        self._remove_weld()
        if self._floor is not None:
            self.scene.remove_entity(self._floor)
            self._floor = None
        if self._articulation is not None:
            self.scene.remove_articulation(self._articulation)
            self._articulation = None
        self._spec = None


def _respec(spec: SceneSpec, size: tuple[int, int]) -> SceneSpec:
    from dataclasses import replace

    return replace(spec, camera=spec.camera.with_size(*size))


_WORLDS: dict[tuple[bool, tuple[int, int]], SapienWorld] = {}


def get_world(render: bool = False, image_size: int | tuple[int, int] = DEFAULT_IMAGE_SIZE) -> SapienWorld:
    """The process-wide :class:`SapienWorld` for ``(render, image_size)``, created on first use.

    One render-mode world per process is the intended use (each new Scene compiles shaders for seconds);
    physics-only worlds are cheap.
    """
    size = (image_size, image_size) if isinstance(image_size, int) else tuple(image_size)
    key = (render, size)
    if key not in _WORLDS:
        _WORLDS[key] = SapienWorld(render=render, image_size=size)
    return _WORLDS[key]


__all__ = ["BASE_LINK", "GRIPPER_LINK", "NO_LINK", "AttemptResult", "Observation", "SapienWorld", "get_world"]
