"""Offscreen rendering of an apartment from the agent's camera.

One :class:`Renderer` owns a GL context and renders RGB, metric depth, the target's visible
mask, whole-frame segmentation, and the target alone (also in the enlarged "amodal" window).
Images are ``[H, W, ...]`` with row 0 at the top. Rooms the camera cannot see through any
doorway, and objects outside the horizontal field of view, are culled before drawing.
"""

from __future__ import annotations

import copy
import importlib.util
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from evar.errors import ConfigError, EvarError
from evar.world.scene.apartment import MAX_OFFSCREEN, Apartment
from evar.world.sim.kinematics import AgentConfig, AgentPose

TARGET_GROUP = 3
RESOLUTIONS: dict[str, tuple[int, int]] = {"fast": (128, 160), "default": (256, 320),
                                           "paper": (640, 800)}
"""Named resolution profiles (H, W)."""


def _load_torchvision_first() -> None:
    """Load torchvision (when installed) before any GL context exists: loading its C
    extension after MuJoCo has created an EGL context segfaults (Mesa llvmpipe), so a
    process that renders first and recognises later would crash."""
    if importlib.util.find_spec("torchvision") is not None:
        import torchvision  # noqa: F401


class SceneObject(Protocol):
    """What the renderer needs to know of one object."""

    geom_ids: np.ndarray
    center: np.ndarray
    half_extents: np.ndarray


class Scene(Protocol):
    """A compiled scene: an :class:`~evar.world.scene.apartment.Apartment` or a preview studio."""

    model: mujoco.MjModel
    data: mujoco.MjData
    geom_object: np.ndarray
    geom_room: np.ndarray

    @property
    def objects(self) -> Sequence[SceneObject]: ...


class RenderError(EvarError):
    """Offscreen rendering is not available on this machine."""


_current: list[object | None] = [None]  # the renderer whose GL context is current


def vertical_fov(hfov_deg: float, height: int, width: int) -> float:
    """Vertical field of view (deg) of an ``height x width`` image with ``hfov_deg``."""
    return math.degrees(2 * math.atan(math.tan(math.radians(hfov_deg) / 2) * height / width))


def enlarged_fovy(fovy_deg: float, factor: float = 2.0) -> float:
    """Vertical FOV of a window ``factor`` times larger at the same focal length."""
    return math.degrees(2 * math.atan(factor * math.tan(math.radians(fovy_deg) / 2)))


@dataclass
class Frame:
    """One rendered view. ``depth`` (metres) and ``target_mask`` are None unless asked for."""

    rgb: np.ndarray
    depth: np.ndarray | None = None
    target_mask: np.ndarray | None = None


class Renderer:
    """Renders one apartment at ``height x width`` pixels, with a private copy of its model
    (nothing it does changes ``apartment.model``).

    Args:
        apartment: the compiled apartment (or any :class:`Scene` when ``cull`` is False).
        height, width: image size; at most 640x800 (the enlarged window doubles it).
        agent: the camera's height, field of view (``hfov_deg``) and tilt conventions.
        cull: skip rooms and objects the camera cannot see (never changes the image).
    """

    def __init__(self, apartment: Scene, height: int, width: int, *,
                 agent: AgentConfig | None = None, cull: bool = True) -> None:
        if not (8 <= height <= MAX_OFFSCREEN[0] // 2 and 8 <= width <= MAX_OFFSCREEN[1] // 2):
            raise ConfigError(f"resolution must be between 8x8 and {MAX_OFFSCREEN[0] // 2}x"
                              f"{MAX_OFFSCREEN[1] // 2}, got {height}x{width}")
        self.apartment = apartment
        # our own copy: choosing a target, culling and the field of view write into the
        # model, which the scene's other users (a sampler, another renderer) must not see
        self.model = copy.copy(apartment.model)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)
        self.height, self.width = height, width
        self.agent = agent or AgentConfig()
        self.vfov_deg = vertical_fov(self.agent.hfov_deg, height, width)
        self.cull = cull
        _load_torchvision_first()
        self._gl = None
        try:
            self._gl = mujoco.GLContext(MAX_OFFSCREEN[1], MAX_OFFSCREEN[0])
            _current[0] = None  # no renderer's context is current once this one was made so
            self._gl.make_current()
            self._context = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        except Exception as error:
            if self._gl is not None:  # the context was made, its MjrContext failed
                self._gl.free()
                self._gl = None
            raise RenderError(
                f"cannot create an offscreen OpenGL context with MUJOCO_GL="
                f"{os.environ.get('MUJOCO_GL', '(unset)')}: {error}. Install libegl1 "
                "libgl1-mesa-dri libegl-mesa0 (or libosmesa6 with MUJOCO_GL=osmesa), and "
                "import evar.world before mujoco or set MUJOCO_GL yourself") from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        _current[0] = self
        self._scene = mujoco.MjvScene(self.model, maxgeom=self.model.ngeom + 100)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._option_all = mujoco.MjvOption()
        for group in range(6):
            self._option_all.geomgroup[group] = 1
        self._option_target = mujoco.MjvOption()
        for group in range(6):
            self._option_target.geomgroup[group] = int(group == TARGET_GROUP)
        self._alpha = self.model.geom_rgba[:, 3].copy()
        self._target: int | None = None
        self._target_geoms = np.zeros(0, dtype=np.int64)
        extent = self.model.stat.extent
        self._znear = self.model.vis.map.znear * extent
        self._zfar = self.model.vis.map.zfar * extent
        if cull and not isinstance(apartment, Apartment):
            raise ConfigError("culling needs an Apartment (its floor plan); pass cull=False")
        self._culling = _Culler(apartment) if isinstance(apartment, Apartment) and cull else None

    def close(self) -> None:
        """Release the GL context (also done when the renderer is garbage collected)."""
        gl = getattr(self, "_gl", None)
        if gl is not None:
            # free the GL objects in their own context (freeing them while another renderer's
            # context is current would delete that one's textures and buffers instead)
            gl.make_current()
            self._context.free()
            gl.free()
            self._gl = None
            _current[0] = None  # the next render of any renderer binds its own context

    # -- target -----------------------------------------------------------------------------

    def set_target(self, object_index: int | None) -> None:
        """Choose the object whose mask is rendered (its geoms move to group 3)."""
        self.model.geom_group[self._target_geoms] = 0
        if object_index is None:
            self._target, self._target_geoms = None, np.zeros(0, dtype=np.int64)
            return
        if not 0 <= object_index < len(self.apartment.objects):
            raise ConfigError(f"object index {object_index} out of range "
                              f"0-{len(self.apartment.objects) - 1}")
        self._target = object_index
        self._target_geoms = self.apartment.objects[object_index].geom_ids
        self.model.geom_group[self._target_geoms] = TARGET_GROUP

    # -- camera -----------------------------------------------------------------------------

    def _place_camera(self, pose: AgentPose, fovy: float) -> None:
        cam = self._camera
        cam.azimuth = math.degrees(pose.yaw)
        cam.elevation = math.degrees(pose.tilt)
        cam.distance = 1.0
        ce, se = math.cos(pose.tilt), math.sin(pose.tilt)
        cam.lookat[:] = [pose.x + ce * math.cos(pose.yaw), pose.y + ce * math.sin(pose.yaw),
                         self.agent.camera_height + se]
        self.model.vis.global_.fovy = fovy

    def _draw(self, option: mujoco.MjvOption, height: int, width: int, *, rgb: bool,
              depth: bool, segment: bool = False) -> tuple[np.ndarray | None, np.ndarray | None]:
        if _current[0] is not self:  # another renderer's context was made current since
            if self._gl is None:
                raise RenderError("this Renderer was closed")
            self._gl.make_current()
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
            _current[0] = self
        mujoco.mjv_updateScene(self.model, self.data, option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = segment
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segment
        viewport = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_render(viewport, self._scene, self._context)
        color = np.empty((height, width, 3), dtype=np.uint8) if rgb else None
        zbuf = np.empty((height, width), dtype=np.float32) if depth else None
        mujoco.mjr_readPixels(color, zbuf, viewport, self._context)
        # OpenGL's rows run bottom-up: flipped into C-contiguous arrays (torch.from_numpy and
        # other users refuse negative strides)
        return (None if color is None else np.ascontiguousarray(color[::-1]),
                None if zbuf is None else np.ascontiguousarray(zbuf[::-1]))

    def _apply_culling(self, pose: AgentPose, fovy: float, width: int, height: int) -> None:
        if self._culling is None:
            return
        visible = self._culling.visible_geoms(pose, fovy, width / height)
        if self._target is not None:
            visible[self._target_geoms] = True
        self.model.geom_rgba[:, 3] = np.where(visible, self._alpha, 0.0)

    def _restore(self) -> None:
        if self._culling is not None:
            self.model.geom_rgba[:, 3] = self._alpha

    def to_metres(self, zbuf: np.ndarray) -> np.ndarray:
        """Convert an OpenGL depth buffer (0-1) to distance along the view axis (m)."""
        near, far = self._znear, self._zfar
        return near / (1.0 - zbuf * (1.0 - near / far))

    # -- public renders ---------------------------------------------------------------------

    def render(self, pose: AgentPose, *, depth: bool = False, target_mask: bool = False
               ) -> Frame:
        """RGB (and optionally metric depth and the target's visible mask) from ``pose``.

        The visible mask is where the target, drawn alone, is at the depth of the full frame:
        one full render plus one render of the target's few geoms, instead of a second full
        segmentation pass.
        """
        if target_mask and self._target is None:
            raise ConfigError("render(target_mask=True) needs set_target() first")
        fovy = self.vfov_deg
        self._place_camera(pose, fovy)
        self._apply_culling(pose, fovy, self.width, self.height)
        try:
            rgb, zbuf = self._draw(self._option_all, self.height, self.width, rgb=True,
                                   depth=depth or target_mask)
            frame = Frame(rgb=rgb)  # type: ignore[arg-type]
            if target_mask:
                assert zbuf is not None
                _, target_z = self._draw(self._option_target, self.height, self.width,
                                         rgb=False, depth=True)
                assert target_z is not None
                frame.target_mask = ((target_z < 1.0) & (target_z <= zbuf + 1e-7)).astype(
                    np.uint8)
            if depth:
                assert zbuf is not None
                frame.depth = self.to_metres(zbuf)
        finally:
            self._restore()
        return frame

    def render_segmentation(self, pose: AgentPose) -> np.ndarray:
        """Per-pixel object index (-1 for walls, floors, ceilings and background), [H, W]."""
        fovy = self.vfov_deg
        self._place_camera(pose, fovy)
        self._apply_culling(pose, fovy, self.width, self.height)
        try:
            color, _ = self._draw(self._option_all, self.height, self.width, rgb=True,
                                  depth=False, segment=True)
            assert color is not None
            ids = (color[:, :, 0].astype(np.int64) + (color[:, :, 1].astype(np.int64) << 8)
                   + (color[:, :, 2].astype(np.int64) << 16))
            lookup = np.full(self._scene.ngeom + 1, -1, dtype=np.int64)
            for k in range(self._scene.ngeom):
                geom = self._scene.geoms[k]
                if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.segid >= 0:
                    lookup[geom.segid + 1] = self.apartment.geom_object[geom.objid]
            return lookup[np.clip(ids, 0, self._scene.ngeom)]
        finally:
            self._restore()

    def render_target_alone(self, pose: AgentPose, *, enlarged: bool = False) -> np.ndarray:
        """The target's mask with nothing else drawn: ``[H, W]``, or ``[2H, 2W]`` when
        ``enlarged`` (same focal length, twice the field on each side: the amodal window)."""
        if self._target is None:
            raise ConfigError("render_target_alone() needs set_target() first")
        factor = 2 if enlarged else 1
        fovy = enlarged_fovy(self.vfov_deg, factor) if enlarged else self.vfov_deg
        self._place_camera(pose, fovy)
        _, zbuf = self._draw(self._option_target, self.height * factor, self.width * factor,
                             rgb=False, depth=True)
        assert zbuf is not None
        return (zbuf < 1.0).astype(np.uint8)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


class _Culler:
    """Which geoms can appear in a view.

    Rooms: 2-D portal culling. The camera's room is visible over the horizontal field of view;
    a neighbour is visible when its doorway's angular interval overlaps the interval through
    which its parent room is seen, and so on recursively. Rooms are convex rectangles and only
    doorways connect them, so this never drops a visible room. Objects: also dropped when
    their bounding circle lies outside the horizontal field of view.
    """

    PORTAL_PAD = 0.03  # metres added to each side of a doorway, for safety

    def __init__(self, apartment: Apartment) -> None:
        self.plan = apartment.plan
        self.geom_room = apartment.geom_room
        self.geom_object = apartment.geom_object
        objects = apartment.objects
        self.object_xy = np.array([o.center[:2] for o in objects]).reshape(-1, 2)
        self.object_radius = np.array([np.hypot(*o.half_extents[:2]) for o in objects])
        self.portals: dict[int, list[tuple[int, tuple[float, float], tuple[float, float]]]] = {}
        for d in self.plan.doorways:
            half = d.width / 2 + self.PORTAL_PAD
            if d.vertical:
                ends = ((d.line, d.center - half), (d.line, d.center + half))
            else:
                ends = ((d.center - half, d.line), (d.center + half, d.line))
            a, b = d.rooms
            self.portals.setdefault(a, []).append((b, *ends))
            self.portals.setdefault(b, []).append((a, *ends))

    def visible_rooms(self, x: float, y: float, yaw: float, half_hfov: float) -> np.ndarray:
        """Indices of rooms visible from ``(x, y)`` within ``yaw +- half_hfov``."""
        start = [r.index for r in self.plan.rooms if r.x0 - 0.1 <= x <= r.x1 + 0.1
                 and r.y0 - 0.1 <= y <= r.y1 + 0.1]
        seen: set[int] = set(start)
        stack = [(room, -half_hfov, half_hfov, frozenset([room])) for room in start]
        while stack:
            room, lo, hi, path = stack.pop()
            for other, p, q in self.portals.get(room, []):
                if other in path:
                    continue
                angles = [(math.atan2(py - y, px - x) - yaw + math.pi) % (2 * math.pi) - math.pi
                          for px, py in (p, q)]
                a0, a1 = min(angles), max(angles)
                if a1 - a0 > math.pi:  # the doorway straddles the direction behind the camera
                    a0, a1 = a1, a0 + 2 * math.pi
                    if a0 > hi:
                        a0, a1 = a0 - 2 * math.pi, a1 - 2 * math.pi
                new_lo, new_hi = max(lo, a0), min(hi, a1)
                if new_lo < new_hi:
                    seen.add(other)
                    stack.append((other, new_lo, new_hi, path | {other}))
        return np.array(sorted(seen), dtype=np.int64)

    def visible_geoms(self, pose: AgentPose, fovy_deg: float, aspect: float) -> np.ndarray:
        """Boolean mask over geoms that may be drawn from ``pose``."""
        half_v = math.radians(fovy_deg) / 2
        half_h = math.atan(math.tan(half_v) * aspect)
        # a tilted camera sees wider at its top/bottom corners; pad generously
        half_h = min(math.pi, half_h / max(math.cos(abs(pose.tilt) + half_v), 0.2) + 0.15)
        rooms = self.visible_rooms(pose.x, pose.y, pose.yaw, half_h)
        room_ok = np.isin(self.geom_room, rooms) | (self.geom_room < 0)
        dx = self.object_xy[:, 0] - pose.x
        dy = self.object_xy[:, 1] - pose.y
        dist = np.hypot(dx, dy)
        bearing = np.abs((np.arctan2(dy, dx) - pose.yaw + math.pi) % (2 * math.pi) - math.pi)
        slack = np.arcsin(np.clip(self.object_radius / np.maximum(dist, 1e-6), 0, 1))
        in_view = (bearing <= half_h + slack) | (dist <= self.object_radius + 0.3)
        object_ok = np.ones_like(room_ok)
        has_object = self.geom_object >= 0
        object_ok[has_object] = in_view[self.geom_object[has_object]]
        return room_ok & object_ok
