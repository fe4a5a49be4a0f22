"""MarkerSpec ↔ visualization_msgs/MarkerArray, and the ROS status messages → StatusView.

Message classes only (no rclpy), so this is tested without a middleware.
"""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ltsc_gui_bridge.markers import MarkerKind, MarkerSpec, StatusView
from ltsc_msgs.msg import ButtonState, ControllerStatus

_MARKER_TYPES = {
    MarkerKind.SPHERE: Marker.SPHERE,
    MarkerKind.TRIANGLE_LIST: Marker.TRIANGLE_LIST,
    MarkerKind.LINE_LIST: Marker.LINE_LIST,
    MarkerKind.LINE_STRIP: Marker.LINE_STRIP,
    MarkerKind.TEXT: Marker.TEXT_VIEW_FACING,
}


def _color(rgba: Sequence[float]) -> ColorRGBA:
    r, g, b, a = (float(v) for v in rgba)
    return ColorRGBA(r=r, g=g, b=b, a=a)


def marker_from_spec(spec: MarkerSpec, *, frame_id: str, stamp: Time) -> Marker:
    """One ADD marker (no lifetime: it stays until replaced or deleted)."""
    marker = Marker()
    marker.header.frame_id = frame_id
    marker.header.stamp = stamp
    marker.ns = spec.ns
    marker.id = spec.id
    marker.type = _MARKER_TYPES[spec.kind]
    marker.action = Marker.ADD
    marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = spec.position
    o = marker.pose.orientation
    o.x, o.y, o.z, o.w = spec.orientation
    marker.scale.x, marker.scale.y, marker.scale.z = spec.scale
    marker.color = _color(spec.rgba)
    marker.points = [Point(x=p[0], y=p[1], z=p[2]) for p in spec.points]
    marker.colors = [_color(c) for c in spec.colors]
    marker.text = spec.text
    marker.frame_locked = False
    return marker


def marker_array_from_specs(
    specs: Sequence[MarkerSpec], *, frame_id: str, stamp: Time
) -> MarkerArray:
    """A DELETEALL first (so records or a trail that went away vanish), then every marker."""
    clear = Marker()
    clear.header.frame_id = frame_id
    clear.header.stamp = stamp
    clear.action = Marker.DELETEALL
    array = MarkerArray()
    array.markers = [clear] + [marker_from_spec(s, frame_id=frame_id, stamp=stamp) for s in specs]
    return array


class MarkerArrayBuilder:
    """:func:`marker_array_from_specs` that reuses the message of a spec that did not change.

    Building Marker messages is the costly part of a 30 Hz marker stream (the cone alone is
    144 points); obstacles, target and records rarely change, so their messages are kept
    from one array to the next (only the stamp is refreshed).
    """

    def __init__(self, frame_id: str) -> None:
        self._frame_id = frame_id
        self._cache: dict[MarkerSpec, Marker] = {}

    def build(self, specs: Sequence[MarkerSpec], stamp: Time) -> MarkerArray:
        cache: dict[MarkerSpec, Marker] = {}
        markers = []
        for spec in specs:
            marker = self._cache.get(spec)
            if marker is None:
                marker = marker_from_spec(spec, frame_id=self._frame_id, stamp=stamp)
            marker.header.stamp = stamp
            cache[spec] = marker
            markers.append(marker)
        self._cache = cache
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = self._frame_id
        clear.header.stamp = stamp
        return MarkerArray(markers=[clear, *markers])


def status_view_from_messages(
    status: ControllerStatus | None,
    buttons: ButtonState | None,
    *,
    controller_alive: bool,
) -> StatusView:
    """The StatusView of the latest messages (either may be missing)."""
    view: dict[str, object] = {}
    if status is not None and controller_alive:
        view.update(
            controller_alive=True,
            mode=int(status.mode),
            task_space=bool(status.task_space),
            joint_limit=bool(status.joint_limit),
            workspace_limit=bool(status.workspace_limit),
            null_space_limit=bool(status.null_space_limit),
            recorded_count=int(status.recorded_count),
            target_reached=bool(status.target_reached),
            in_collision=bool(status.in_collision),
            input_stale=bool(status.input_stale),
            loop_rate_hz=float(status.loop_rate_hz),
            period_p99_ms=float(status.period_p99_ms),
            scenario=str(status.scenario),
            message=str(status.message),
        )
    if buttons is not None:
        view.update(
            buttons_known=True,
            red_pressed=bool(buttons.red_pressed),
            green_pressed=bool(buttons.green_pressed),
            red_presses=int(buttons.red_presses),
            green_presses=int(buttons.green_presses),
        )
    return StatusView(**view)  # type: ignore[arg-type]
