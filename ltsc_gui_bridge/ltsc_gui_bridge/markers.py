"""What the visualization shows, as plain data: obstacles, target cone, records, tip trail, text.

:func:`build_markers` turns a :class:`SceneData` snapshot into :class:`MarkerSpec` items that
mirror ``visualization_msgs/Marker`` (the node converts them with
``ltsc_gui_bridge.marker_conversions``); the browser scene draws the same snapshot with the
same colours. No ROS here, so all of it is tested without a middleware.

All positions are in the robot base frame ``iiwa_link_0`` (m); quaternions are (x, y, z, w)
as in ROS messages; colours are RGBA in 0..1.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
import numpy.typing as npt
from ltsc_control.core.modes import Mode
from ltsc_control.core.rotations import quaternion_xyzw

FloatArray = npt.NDArray[np.float64]
RGBA = tuple[float, float, float, float]

# The paper's GUI: obstacles red, target pink turning green when reached.
OBSTACLE_RGBA: RGBA = (0.85, 0.1, 0.1, 0.55)
OBSTACLE_COLLISION_RGBA: RGBA = (1.0, 0.0, 0.0, 0.95)  # collision highlighted: opaque, bright
TARGET_RGBA: RGBA = (1.0, 0.41, 0.71, 0.85)  # pink
TARGET_REACHED_RGBA: RGBA = (0.1, 0.8, 0.2, 0.9)  # green
TRAIL_RGBA: RGBA = (0.1, 0.45, 0.95, 0.9)
TEXT_RGBA: RGBA = (1.0, 1.0, 1.0, 1.0)
AXIS_RGBA: tuple[RGBA, RGBA, RGBA] = (
    (1.0, 0.0, 0.0, 1.0),
    (0.0, 0.8, 0.0, 1.0),
    (0.0, 0.3, 1.0, 1.0),
)

TARGET_CONE_HEIGHT = 0.08  # m, apex at the target tip point, opening back along −z_tip
TARGET_CONE_RADIUS = 0.025  # m
TEXT_POSITION = (0.0, 0.0, 1.55)  # m, above the robot base
TEXT_HEIGHT = 0.05  # m, RViz text size
TRAIL_WIDTH = 0.004  # m
RECORD_AXES_WIDTH = 0.006  # m

MODE_NAMES = {int(mode): mode.label for mode in Mode}  # 0: "null space", 1: "naive", ...


def mode_label(mode: int) -> str:
    """``null space control``, ``naive task space control`` or ``learned task space control``."""
    if mode not in MODE_NAMES:
        return f"unknown mode {mode}"
    return Mode(mode).control_label


class MarkerKind(Enum):
    """The visualization_msgs/Marker types used here."""

    SPHERE = "sphere"
    TRIANGLE_LIST = "triangle_list"
    LINE_LIST = "line_list"
    LINE_STRIP = "line_strip"
    TEXT = "text"


@dataclass(frozen=True)
class Obstacle:
    """A sphere to avoid: centre (3,) m, radius m."""

    center: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class TargetPose:
    """The goal tip pose: position (3,) m, rotation (3, 3) (columns: tip axes in base)."""

    position: FloatArray
    rotation: FloatArray


@dataclass(frozen=True)
class StatusView:
    """What the text marker and the status panel say (from ControllerStatus + ButtonState).

    ``controller_alive`` is false while no status arrived within the status timeout;
    ``buttons_known`` is false until the handle has published its button state.
    """

    controller_alive: bool = False
    mode: int = 1
    task_space: bool = True
    joint_limit: bool = False
    workspace_limit: bool = False
    null_space_limit: bool = False
    recorded_count: int = 0
    target_reached: bool = False
    in_collision: bool = False
    input_stale: bool = False
    loop_rate_hz: float = 0.0
    period_p99_ms: float = 0.0
    scenario: str = ""
    message: str = ""
    buttons_known: bool = False
    red_pressed: bool = False
    green_pressed: bool = False
    red_presses: int = 0
    green_presses: int = 0

    @property
    def active_limits(self) -> list[str]:
        """Names of the limits the controller reports as active."""
        names = []
        if self.joint_limit:
            names.append("joint")
        if self.workspace_limit:
            names.append("work-space")
        if self.null_space_limit:
            names.append("null-space")
        return names


def button_text(known: bool, pressed: bool, presses: int) -> str:
    if not known:
        return "unknown"
    return f"{'pressed' if pressed else 'released'} ({presses}×)"


def status_lines(status: StatusView) -> list[str]:
    """The text of the status marker, one item per line."""
    if not status.controller_alive:
        return ["controller: no status"]
    limits = status.active_limits
    lines = [
        f"mode: {mode_label(status.mode)}",
        f"red: {button_text(status.buttons_known, status.red_pressed, status.red_presses)}"
        f"   green: "
        f"{button_text(status.buttons_known, status.green_pressed, status.green_presses)}",
        f"recorded poses: {status.recorded_count}",
        f"limit: {', '.join(limits)}" if limits else "limits: none active",
    ]
    if status.input_stale:
        lines.append("handle input stale")
    if status.in_collision:
        lines.append("COLLISION")
    if status.target_reached:
        lines.append("target reached")
    lines.append(f"loop: {status.loop_rate_hz:.0f} Hz")
    return lines


@dataclass(frozen=True)
class MarkerSpec:
    """One marker, field for field what visualization_msgs/Marker needs.

    position (3,) m and orientation (x, y, z, w): the marker pose in the base frame.
    scale (3,): per kind as in RViz (sphere: diameters; lines: x = width; text: z = height;
    triangle list: 1, 1, 1). points (n, 3) in the marker frame; colors (n, 4) per point or
    empty (then rgba for all).
    """

    ns: str
    id: int
    kind: MarkerKind
    rgba: RGBA
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    points: tuple[tuple[float, float, float], ...] = ()
    colors: tuple[RGBA, ...] = ()
    text: str = ""


@dataclass(frozen=True)
class SceneData:
    """A snapshot of everything drawn: from the scenario, the records, the tip and status."""

    obstacles: tuple[Obstacle, ...] = ()
    target: TargetPose | None = None
    records: tuple[tuple[FloatArray, FloatArray], ...] = ()  # (position (3,), rotation (3, 3))
    trail: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    status: StatusView = field(default_factory=StatusView)


def cone_mesh(
    height: float = TARGET_CONE_HEIGHT, radius: float = TARGET_CONE_RADIUS, segments: int = 24
) -> tuple[FloatArray, npt.NDArray[np.int32]]:
    """Vertices (n, 3) and faces (m, 3) of a closed cone, apex at the origin, base at z = −height.

    The faces wind counter-clockwise seen from outside (normals point out).
    """
    if not (height > 0 and radius > 0 and segments >= 3):
        raise ValueError("cone_mesh: height and radius must be > 0 and segments >= 3")
    angles = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    rim = np.stack(
        [radius * np.cos(angles), radius * np.sin(angles), -height * np.ones(segments)], 1
    )
    vertices = np.vstack([[0.0, 0.0, 0.0], [0.0, 0.0, -height], rim])
    faces = []
    for i in range(segments):
        a, b = 2 + i, 2 + (i + 1) % segments
        faces.append((0, a, b))  # side: apex, rim i, rim i+1 (outward normal)
        faces.append((1, b, a))  # base cap, facing −z
    return vertices, np.asarray(faces, dtype=np.int32)


@functools.cache
def _cone_triangle_points() -> tuple[tuple[float, float, float], ...]:
    """The default cone as a triangle list (three points per face), built once."""
    vertices, faces = cone_mesh()
    return tuple(_tuple3(vertices[k]) for face in faces for k in face)


def _tuple3(v: npt.ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def build_markers(scene: SceneData, *, record_axes_length: float = 0.06) -> list[MarkerSpec]:
    """The markers of one snapshot, in a stable order (ns, id).

    obstacles/i: red spheres (opaque bright red while the arm is in collision);
    target/0: the cone as a triangle list (pink, green once reached); records/0: one
    line list with three axes per recorded pose; trail/0: the tip trail (line strip, from
    two points on); status/0: the text above the robot.
    """
    status = scene.status
    markers: list[MarkerSpec] = []
    colliding = status.controller_alive and status.in_collision
    for i, obstacle in enumerate(scene.obstacles):
        d = 2.0 * obstacle.radius
        markers.append(
            MarkerSpec(
                ns="obstacles",
                id=i,
                kind=MarkerKind.SPHERE,
                rgba=OBSTACLE_COLLISION_RGBA if colliding else OBSTACLE_RGBA,
                position=_tuple3(obstacle.center),
                scale=(d, d, d),
            )
        )
    if scene.target is not None:
        points = _cone_triangle_points()
        reached = status.controller_alive and status.target_reached
        markers.append(
            MarkerSpec(
                ns="target",
                id=0,
                kind=MarkerKind.TRIANGLE_LIST,
                rgba=TARGET_REACHED_RGBA if reached else TARGET_RGBA,
                position=_tuple3(scene.target.position),
                orientation=quaternion_xyzw(scene.target.rotation),
                points=points,
            )
        )
    if scene.records:
        points_list: list[tuple[float, float, float]] = []
        colors: list[RGBA] = []
        for position, rotation in scene.records:
            p = np.asarray(position, dtype=np.float64).reshape(3)
            R = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
            for axis in range(3):
                points_list += [_tuple3(p), _tuple3(p + record_axes_length * R[:, axis])]
                colors += [AXIS_RGBA[axis], AXIS_RGBA[axis]]
        markers.append(
            MarkerSpec(
                ns="records",
                id=0,
                kind=MarkerKind.LINE_LIST,
                rgba=(1.0, 1.0, 1.0, 1.0),
                scale=(RECORD_AXES_WIDTH, 0.0, 0.0),
                points=tuple(points_list),
                colors=tuple(colors),
            )
        )
    trail = np.asarray(scene.trail, dtype=np.float64).reshape(-1, 3)
    if len(trail) >= 2:
        markers.append(
            MarkerSpec(
                ns="trail",
                id=0,
                kind=MarkerKind.LINE_STRIP,
                rgba=TRAIL_RGBA,
                scale=(TRAIL_WIDTH, 0.0, 0.0),
                points=tuple(_tuple3(p) for p in trail),
            )
        )
    markers.append(
        MarkerSpec(
            ns="status",
            id=0,
            kind=MarkerKind.TEXT,
            rgba=TEXT_RGBA,
            position=TEXT_POSITION,
            scale=(0.0, 0.0, TEXT_HEIGHT),
            text="\n".join(status_lines(status)),
        )
    )
    return markers


class TipTrail:
    """The last ``length`` tip positions, each at least ``min_step`` m from the one before.

    A step longer than ``max_jump`` m between two pushes is no motion the controller makes
    (at most 0.035 m/s) but a jump (set_configuration, a scenario reset): the trail starts
    anew from there instead of drawing a line through space.
    """

    def __init__(self, length: int, min_step: float, max_jump: float = math.inf) -> None:
        if length < 2:
            raise ValueError(f"trail_length: must be >= 2, got {length}")
        if not min_step >= 0.0:
            raise ValueError(f"trail_min_step: must be >= 0 m, got {min_step}")
        if not max_jump > min_step:
            raise ValueError(f"trail_max_jump: must be > trail_min_step, got {max_jump}")
        self._points: deque[FloatArray] = deque(maxlen=length)
        self._min_step = float(min_step)
        self._max_jump = float(max_jump)
        self.version = 0  # bumps on every change, so a drawer can skip unchanged trails

    def push(self, position: npt.ArrayLike) -> bool:
        """Add ``position`` (3,) if it moved far enough; returns whether it was added."""
        p = np.asarray(position, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(p)):
            return False
        if self._points:
            step = float(np.linalg.norm(p - self._points[-1]))
            if step < self._min_step:
                return False
            if step > self._max_jump:
                self._points.clear()
        self._points.append(p.copy())
        self.version += 1
        return True

    def clear(self) -> None:
        self._points.clear()
        self.version += 1

    def __len__(self) -> int:
        return len(self._points)

    @property
    def points(self) -> FloatArray:
        """(n, 3) oldest first."""
        if not self._points:
            return np.zeros((0, 3))
        return np.stack(list(self._points))


def obstacles_from(spheres: Sequence[tuple[Sequence[float], float]]) -> tuple[Obstacle, ...]:
    """Obstacles from (centre (3,), radius) pairs."""
    return tuple(Obstacle(center=_tuple3(c), radius=float(r)) for c, r in spheres)
