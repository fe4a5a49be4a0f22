"""The browser GUI (viser): the 3D scene, the status panel, the controls and the virtual handle.

viser serves its prebuilt web client from its wheel (no network needed) and keeps every
connected browser in sync. This module knows no ROS: the node feeds it snapshots
(:meth:`WebGui.set_robot`, :meth:`WebGui.set_scene`, :meth:`WebGui.set_status`) and
receives what the person does as :class:`GuiAction` items through ``on_action`` (called
on viser's threads: the callee must only enqueue) and through :class:`HandleGrip`.

Layout. Scene: the robot drawn from its URDF primitives in the URDF's link tree,
obstacles as red spheres, the target as a cone (pink, green when
reached), recorded poses as small frames, the tip trail, and the virtual handle: a
transform gizmo at its rest pose with a knob; dragging it (arrows: translate, rings:
rotate) pushes the robot like the real handle; letting go springs it back to rest.
Panel: status table, the red and green handle buttons, the mode selector, the virtual
handle's live force, scenario loading, records (clear / save / load), the last result.
"""

from __future__ import annotations

import contextlib
import math
import socket
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import viser
from ltsc_control.core.errors import LtscError
from ltsc_control.core.rotations import rotation_to_wxyz

from ltsc_gui_bridge.markers import (
    MODE_NAMES,
    OBSTACLE_COLLISION_RGBA,
    OBSTACLE_RGBA,
    TARGET_REACHED_RGBA,
    TARGET_RGBA,
    TRAIL_RGBA,
    SceneData,
    StatusView,
    button_text,
    cone_mesh,
    mode_label,
)
from ltsc_gui_bridge.urdf_visuals import LinkVisual, UrdfJoint, link_paths, root_link
from ltsc_gui_bridge.virtual_handle import HandleGrip, HandleSpring

FloatArray = npt.NDArray[np.float64]

# The view a page opens with (base frame, m): the arm from the front right, handle in sight.
CAMERA_POSITION = (1.75, -1.55, 1.2)
CAMERA_LOOK_AT = (0.3, -0.1, 0.45)
CAMERA_FOV = float(np.deg2rad(50.0))  # vertical field of view (rad)

JOINT_DRAW_TOLERANCE = 1e-4  # rad: smaller joint changes are not redrawn (< 0.2 mm at the tip)
COLLISION_RGB = (255, 25, 25)  # robot links while the arm is in collision
HANDLE_KNOB_RGB = (50, 50, 64)
RECORD_AXES_LENGTH = 0.06  # m (the markers use the node parameter; this is the fallback)

RECORD_ACTIONS = ("Clear", "Save", "Load")  # state/clear, state/save, state/load
MODE_OPTIONS = tuple(MODE_NAMES[m] for m in sorted(MODE_NAMES))  # "null space", "naive", "learned"


class GuiStartError(LtscError):
    """The browser GUI cannot be served (port in use, bad address)."""


@dataclass(frozen=True)
class GuiAction:
    """Something the person asked for in the page.

    kind: "press" (value: 0 red, 1 green), "set_mode" (value: mode number),
    "load_scenario" (path, flag = move to the start configuration), "clear_records",
    "save_records" (path), "load_records" (path).
    """

    kind: str
    value: int = 0
    path: str = ""
    flag: bool = False


def check_port_free(host: str, port: int) -> None:
    """Raise GuiStartError naming the port if ``host:port`` cannot be bound right now.

    viser would silently move to the next free port; the GUI's address must be the one
    asked for, so the bridge checks first.
    """
    if port == 0:
        return
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise GuiStartError(f"gui_host: cannot resolve {host!r}: {exc}") from None
    family, socktype, proto, _, address = infos[0]
    with socket.socket(family, socktype, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server will
        try:
            probe.bind(address)
        except OSError as exc:
            raise GuiStartError(
                f"gui_port: cannot listen on {host}:{port} ({exc.strerror or exc}); another "
                "program (or another ltsc GUI) uses it; choose another port with "
                "-p gui_port:=<port>, or 0 for any free one"
            ) from None


def _rgb(rgba: Sequence[float]) -> tuple[int, int, int]:
    """0..1 colour → viser's 0..255 integers (property assignments are not converted)."""
    r, g, b = (round(255.0 * min(1.0, max(0.0, float(c)))) for c in rgba[:3])
    return (r, g, b)


class WebGui:
    """The viser server and everything on the page. Methods are called from one thread
    (the node's), except the callbacks, which viser runs on its own threads."""

    def __init__(
        self,
        *,
        host: str,
        port: int,
        visuals: Sequence[LinkVisual],
        joints: Sequence[UrdfJoint],
        spring: HandleSpring,
        handle_scale: float,
        on_action: Callable[[GuiAction], None],
        record_axes_length: float = RECORD_AXES_LENGTH,
        title: str = "ltsc: learned task space control",
    ) -> None:
        check_port_free(host, port)
        try:
            self._server = viser.ViserServer(host=host, port=port, label=title, verbose=False)
        except OSError as exc:
            raise GuiStartError(
                f"gui: cannot start the web server on {host}:{port}: {exc}"
            ) from exc
        if port != 0 and self._server.get_port() != port:  # taken between check and start
            bound = self._server.get_port()
            self._server.stop()
            raise GuiStartError(
                f"gui_port: {host}:{port} was taken while starting (viser moved to {bound}); "
                "choose another port"
            )
        self._host = host
        self._on_action = on_action
        self._spring = spring
        self._record_axes_length = record_axes_length
        self.grip = HandleGrip(spring.rest_position, spring.rest_wxyz)
        self._lock = threading.Lock()
        self._last_status_text = ""
        self._last_handle_text = ""
        self._shown_mode: int | None = None
        self._collision_shown = False
        self._scene_key: tuple[Any, ...] | None = None
        self._records_key: tuple[Any, ...] | None = None
        self._trail_key: tuple[Any, ...] | None = None
        self._target_reached_shown: bool | None = None
        self._obstacles_colliding: bool | None = None
        self._obstacle_handles: list[Any] = []
        self._record_handles: list[Any] = []
        self._trail_handle: Any = None
        self._target_handle: Any = None
        self._cone_handle: Any = None

        # No share button: it would open a tunnel to a public relay; this GUI stays local.
        self._server.gui.configure_theme(
            control_layout="fixed", show_share_button=False, show_logo=False
        )
        scene = self._server.scene
        scene.set_up_direction("+z")
        self._server.initial_camera.position = CAMERA_POSITION
        self._server.initial_camera.look_at = CAMERA_LOOK_AT
        self._server.initial_camera.fov = CAMERA_FOV
        scene.add_grid("/floor", width=3.0, height=3.0, cell_size=0.1, section_size=0.5)
        self._build_robot(visuals, joints)
        self._build_handle(handle_scale)
        self._build_panel()
        self._server.on_client_disconnect(self._on_disconnect)

    # --- scene -------------------------------------------------------------------------

    def _build_robot(self, visuals: Sequence[LinkVisual], joints: Sequence[UrdfJoint]) -> None:
        scene = self._server.scene
        paths = link_paths(list(joints), root_link(list(joints)))
        self._link_frames: dict[str, Any] = {}
        for link, path in paths.items():
            self._link_frames[link] = scene.add_frame(path, show_axes=False)
        self._joints = [j for j in joints if j.kind != "fixed" and j.child in paths]
        self._joint_angles: dict[str, float] = {}
        for joint in joints:  # every child frame at its joint origin, angle 0
            frame = self._link_frames.get(joint.child)
            if frame is not None:
                frame.position = joint.position
                frame.wxyz = rotation_to_wxyz(joint.child_rotation(0.0))
        self._link_shapes: list[tuple[Any, tuple[int, int, int]]] = []
        for k, visual in enumerate(visuals):
            if visual.link not in paths:
                continue
            name = f"{paths[visual.link]}/visual_{k}"
            color = _rgb(visual.rgba)
            position, wxyz = visual.position, visual.wxyz
            shape: Any
            if visual.kind == "cylinder":
                radius, height = visual.size
                shape = scene.add_cylinder(
                    name, radius=radius, height=height, color=color, position=position, wxyz=wxyz
                )
            elif visual.kind == "sphere":
                shape = scene.add_icosphere(
                    name, radius=visual.size[0], color=color, position=position, wxyz=wxyz
                )
            else:
                shape = scene.add_box(
                    name,
                    dimensions=np.asarray(visual.size),
                    color=color,
                    position=position,
                    wxyz=wxyz,
                )
            self._link_shapes.append((shape, color))

    def _build_handle(self, handle_scale: float) -> None:
        scene = self._server.scene
        rest_p = self._spring.rest_position
        rest_q = self._spring.rest_wxyz
        scene.add_icosphere(
            "/handle_rest", radius=0.012, color=(150, 150, 150), position=tuple(rest_p)
        )
        scene.add_label("/handle_rest/label", "virtual handle: drag me", position=(0.0, 0.0, -0.16))
        self._gizmo = scene.add_transform_controls(
            "/handle",
            scale=handle_scale,
            position=tuple(rest_p),
            wxyz=tuple(rest_q),
            depth_test=False,  # stays grabbable behind the arm
        )
        scene.add_icosphere("/handle/knob", radius=0.03, color=HANDLE_KNOB_RGB)
        self._gizmo.on_update(self._on_gizmo)

    async def _on_gizmo(self, event: viser.TransformControlsEvent) -> None:
        # async: viser awaits it on its event loop, so phases arrive in order.
        target = event.target
        if event.phase == "start":
            self.grip.grab(target.position, target.wxyz, event.client_id)
        elif event.phase == "update":
            self.grip.move(target.position, target.wxyz)
        else:
            self.release_handle()

    def release_handle(self) -> None:
        """Let go of the virtual handle: zero wrench, gizmo back at rest."""
        self.grip.release()
        self._gizmo.position = tuple(self._spring.rest_position)
        self._gizmo.wxyz = tuple(self._spring.rest_wxyz)

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        if self.grip.release_client(client.client_id):
            self.release_handle()

    def set_robot(self, angles: Mapping[str, float]) -> None:
        """Turn the joints to ``angles`` (joint name → rad); only joints that moved more than
        JOINT_DRAW_TOLERANCE are sent (each frame update costs the browser and this thread)."""
        with self._server.atomic():
            for joint in self._joints:
                angle = angles.get(joint.name)
                if angle is None or not math.isfinite(angle):
                    continue
                shown = self._joint_angles.get(joint.name)
                if shown is not None and abs(angle - shown) <= JOINT_DRAW_TOLERANCE:
                    continue
                self._joint_angles[joint.name] = angle
                self._link_frames[joint.child].wxyz = rotation_to_wxyz(joint.child_rotation(angle))

    def set_scene(self, scene: SceneData) -> None:
        """Draw obstacles, target, records and trail of ``scene`` (only what changed)."""
        status = scene.status
        alive = status.controller_alive
        key = (
            tuple((o.center, o.radius) for o in scene.obstacles),
            None
            if scene.target is None
            else (tuple(scene.target.position), tuple(np.ravel(scene.target.rotation))),
        )
        api = self._server.scene
        if key != self._scene_key:
            self._scene_key = key
            for handle in self._obstacle_handles:
                handle.remove()
            self._obstacle_handles = [
                api.add_icosphere(
                    f"/obstacles/{i}",
                    radius=o.radius,
                    color=_rgb(OBSTACLE_RGBA),
                    opacity=OBSTACLE_RGBA[3],
                    position=o.center,
                )
                for i, o in enumerate(scene.obstacles)
            ]
            self._obstacles_colliding = None
            if self._target_handle is not None:
                self._target_handle.remove()
                self._target_handle = None
                self._cone_handle = None
            if scene.target is not None:
                self._target_handle = api.add_frame(
                    "/target",
                    show_axes=False,
                    position=tuple(scene.target.position),
                    wxyz=tuple(rotation_to_wxyz(scene.target.rotation)),
                )
                vertices, faces = cone_mesh()
                self._cone_handle = api.add_mesh_simple(
                    "/target/cone",
                    vertices.astype(np.float32),
                    faces.astype(np.uint32),
                    color=_rgb(TARGET_RGBA),
                    opacity=TARGET_RGBA[3],
                    flat_shading=True,
                    side="double",
                )
            self._target_reached_shown = None
        colliding = alive and status.in_collision
        if colliding != self._obstacles_colliding:
            self._obstacles_colliding = colliding
            rgba = OBSTACLE_COLLISION_RGBA if colliding else OBSTACLE_RGBA
            for handle in self._obstacle_handles:
                handle.color = _rgb(rgba)
                handle.opacity = rgba[3]
        reached = alive and status.target_reached
        if self._cone_handle is not None and reached != self._target_reached_shown:
            self._target_reached_shown = reached
            rgba = TARGET_REACHED_RGBA if reached else TARGET_RGBA
            self._cone_handle.color = _rgb(rgba)
            self._cone_handle.opacity = rgba[3]
        self._draw_records(scene)
        self._draw_trail(scene)

    def _draw_records(self, scene: SceneData) -> None:
        key = tuple((tuple(np.ravel(p)), tuple(np.ravel(R))) for p, R in scene.records)
        if key == self._records_key:
            return
        self._records_key = key
        for handle in self._record_handles:
            handle.remove()
        self._record_handles = [
            self._server.scene.add_frame(
                f"/records/{i}",
                axes_length=self._record_axes_length,
                axes_radius=0.004,
                origin_radius=0.008,
                position=np.ravel(p).astype(np.float64),
                wxyz=rotation_to_wxyz(R),
            )
            for i, (p, R) in enumerate(scene.records)
        ]

    def _draw_trail(self, scene: SceneData) -> None:
        trail = np.asarray(scene.trail, dtype=np.float64).reshape(-1, 3)
        key = (
            len(trail),
            tuple(trail[-1]) if len(trail) else None,
            tuple(trail[0]) if len(trail) else None,
        )
        if key == self._trail_key:
            return
        self._trail_key = key
        if len(trail) < 2:
            if self._trail_handle is not None:
                self._trail_handle.remove()
                self._trail_handle = None
            return
        segments = np.stack([trail[:-1], trail[1:]], axis=1).astype(np.float32)
        if self._trail_handle is None:
            self._trail_handle = self._server.scene.add_line_segments(
                "/trail", segments, colors=_rgb(TRAIL_RGBA), thickness=0.008
            )
        else:
            self._trail_handle.points = segments
            self._trail_handle.colors = np.tile(
                np.asarray(_rgb(TRAIL_RGBA), dtype=np.uint8), (len(segments), 2, 1)
            )

    # --- panel -------------------------------------------------------------------------

    def _build_panel(self) -> None:
        gui = self._server.gui
        self._status_md = gui.add_markdown("*waiting for the controller…*")
        with gui.add_folder("Handle buttons"):
            red = gui.add_button(
                "Red button", color="red", hint="toggle task space / null space control"
            )
            green = gui.add_button(
                "Green button", color="green", hint="record the pose and the configuration"
            )
        red.on_click(lambda _e: self._on_action(GuiAction("press", value=0)))
        green.on_click(lambda _e: self._on_action(GuiAction("press", value=1)))
        with gui.add_folder("Control"):
            self._mode = gui.add_dropdown("Mode", MODE_OPTIONS, initial_value=MODE_NAMES[1])
        self._mode.on_update(self._on_mode)
        with gui.add_folder("Virtual handle"):
            gui.add_markdown(
                "Drag the gizmo in the scene (arrows push, rings twist); it springs back "
                f"when let go. {self._spring.stiffness:g} N/m, "
                f"{self._spring.torque_stiffness:g} N·m/rad."
            )
            self._handle_md = gui.add_markdown("force 0 N, torque 0 N·m")
            release = gui.add_button("Release handle")
        release.on_click(lambda _e: self.release_handle())
        with gui.add_folder("Scenario"):
            self._scenario_path = gui.add_text("Scenario file", "", hint="empty: the default")
            self._scenario_reset = gui.add_checkbox("Move robot to start", True)
            load_scenario = gui.add_button("Load scenario")
        load_scenario.on_click(
            lambda _e: self._on_action(
                GuiAction(
                    "load_scenario",
                    path=self._scenario_path.value.strip(),
                    flag=bool(self._scenario_reset.value),
                )
            )
        )
        with gui.add_folder("Records"):
            self._records_path = gui.add_text(
                "Records file", "", hint="empty: the state node's library file"
            )
            records = gui.add_button_group("Library", RECORD_ACTIONS)
        records.on_click(self._on_records)
        self._message_md = gui.add_markdown("")

    def _on_records(self, event: viser.GuiEvent[Any]) -> None:
        action = str(event.target.value)  # the clicked button of the group
        path = self._records_path.value.strip()
        if action == "Clear":
            self._on_action(GuiAction("clear_records"))
        elif action == "Save":
            self._on_action(GuiAction("save_records", path=path))
        elif action == "Load":
            self._on_action(GuiAction("load_records", path=path))

    def _on_mode(self, event: viser.GuiEvent[Any]) -> None:
        if event.client is None:  # set from Python to mirror the status: not a request
            return
        mode = MODE_OPTIONS.index(self._mode.value)
        if mode != self._shown_mode:
            self._on_action(GuiAction("set_mode", value=mode))

    def set_status(self, status: StatusView, *, drawn_scenario: str = "") -> None:
        """Refresh the status table, the mode selector and the collision highlight.

        drawn_scenario: the name of the scenario the scene shows (flagged if it is not the
        controller's).
        """
        text = status_markdown(status, drawn_scenario=drawn_scenario)
        if text != self._last_status_text:
            self._last_status_text = text
            self._status_md.content = text
        if status.controller_alive and status.mode != self._shown_mode:
            self._shown_mode = status.mode
            if status.mode in MODE_NAMES:
                self._mode.value = MODE_NAMES[status.mode]  # type: ignore[misc]
        colliding = status.controller_alive and status.in_collision
        if colliding != self._collision_shown:
            self._collision_shown = colliding
            with self._server.atomic():
                for shape, color in self._link_shapes:
                    shape.color = COLLISION_RGB if colliding else color

    def show_mode(self) -> None:
        """Put the selector back on the controller's mode (after a refused request)."""
        if self._shown_mode in MODE_NAMES:
            self._mode.value = MODE_NAMES[self._shown_mode]  # type: ignore[misc]

    def set_handle_wrench(self, wrench: npt.ArrayLike, *, heard: bool = True) -> None:
        """Show the wrench the virtual handle applies; ``heard``: someone subscribes to it
        (else the handle simulator is not reading the topic and the handle has no effect)."""
        w = np.asarray(wrench, dtype=np.float64).reshape(6)
        text = (
            f"force ({w[0]:+.1f}, {w[1]:+.1f}, {w[2]:+.1f}) N, "
            f"torque ({w[3]:+.2f}, {w[4]:+.2f}, {w[5]:+.2f}) N·m"
        )
        if not heard:
            text += (
                "  \n**no effect**: nothing subscribes to handle/applied_wrench (start the "
                "handle simulator with input_source topic)"
            )
        if text != self._last_handle_text:
            self._last_handle_text = text
            self._handle_md.content = text

    def show_message(self, text: str, *, ok: bool) -> None:
        """The result of an action: in the panel, and as a notification in every browser."""
        self._message_md.content = f"{'**done**' if ok else '**failed**'}: {markdown_escape(text)}"
        for client in list(self._server.get_clients().values()):
            with contextlib.suppress(Exception):  # a client that is just leaving
                client.add_notification(
                    "done" if ok else "failed",
                    text,
                    auto_close_seconds=4.0 if ok else 8.0,
                    color="green" if ok else "red",
                )

    @property
    def port(self) -> int:
        return int(self._server.get_port())

    @property
    def url(self) -> str:
        host = f"[{self._host}]" if ":" in self._host else self._host
        return f"http://{host}:{self.port}/"

    def stop(self) -> None:
        self._server.stop()


def markdown_escape(text: str) -> str:
    """``text`` shown literally in a markdown block (paths and messages contain ``_``, ``*``)."""
    return "".join("\\" + c if c in "\\`*_{}[]<>()#+-.!|~" else c for c in text)


def status_markdown(status: StatusView, *, drawn_scenario: str = "") -> str:
    """The status table of the panel."""
    if not status.controller_alive:
        return "**controller: no status** (is controller_node running?)"
    limits = status.active_limits
    scenario = markdown_escape(status.scenario) or "none"
    if drawn_scenario != status.scenario:
        scenario += f" (**drawn: {markdown_escape(drawn_scenario) or 'none'}**)"
    rows = [
        ("Scenario", scenario),
        ("Mode", mode_label(status.mode)),
        (
            "Red button",
            button_text(status.buttons_known, status.red_pressed, status.red_presses),
        ),
        (
            "Green button",
            button_text(status.buttons_known, status.green_pressed, status.green_presses),
        ),
        ("Recorded poses", str(status.recorded_count)),
        ("Limit", ", ".join(f"**{name}**" for name in limits) if limits else "none"),
        ("Input", "**stale**" if status.input_stale else "fresh"),
        ("Target", "**reached**" if status.target_reached else "not reached"),
        ("Collision", "**yes**" if status.in_collision else "no"),
        ("Loop", f"{status.loop_rate_hz:.0f} Hz (p99 {status.period_p99_ms:.2f} ms)"),
    ]
    lines = ["| | |", "|---|---|"] + [f"| {name} | {value} |" for name, value in rows]
    return "\n".join(lines)
