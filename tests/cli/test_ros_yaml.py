"""YAML values to ROS messages and back (``ltsc topic pub`` / ``echo``), and type names.

Checked against the generated classes of common_interfaces and ltsc_msgs, and against their
CDR serialization (``rclpy.serialization``, no middleware): what the converter builds is what
a publisher sends.
"""

from __future__ import annotations

import array
import math
import random
from typing import Any

import numpy as np
import pytest
import yaml
from ltsc_control.cli.ros_errors import InterfaceTypeError, MessageValueError
from ltsc_control.cli.ros_interfaces import (
    message_class,
    service_class,
    split_type_name,
    type_name,
)
from ltsc_control.cli.ros_yaml import (
    field_slot,
    field_value,
    fields_of,
    message_to_dict,
    message_to_yaml,
    parse_values,
    set_message_fields,
    slot_type_name,
    value_to_yaml,
)
from rosidl_parser import definition as rosidl


def _fill(type_text: str, values: str, **kwargs: Any) -> Any:
    msg = message_class(type_text)()
    set_message_fields(msg, parse_values(values), **kwargs)
    return msg


def _cdr_round_trip(msg: Any) -> Any:
    from rclpy.serialization import deserialize_message, serialize_message

    return deserialize_message(serialize_message(msg), type(msg))


# --- type names ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "geometry_msgs/msg/WrenchStamped",
        "geometry_msgs/WrenchStamped",
        " geometry_msgs/WrenchStamped",
    ],
)
def test_message_types_resolve_in_both_ros2cli_spellings(text: str) -> None:
    from geometry_msgs.msg import WrenchStamped

    assert message_class(text) is WrenchStamped
    assert type_name(WrenchStamped) == "geometry_msgs/msg/WrenchStamped"


def test_service_types_resolve_and_name_themselves() -> None:
    from std_srvs.srv import Trigger

    from ltsc_msgs.srv import PressButton

    assert service_class("std_srvs/srv/Trigger") is Trigger
    assert service_class("ltsc_msgs/PressButton") is PressButton
    assert type_name(PressButton) == "ltsc_msgs/srv/PressButton"
    assert split_type_name("ltsc_msgs/PressButton", "srv") == ("ltsc_msgs", "srv", "PressButton")


@pytest.mark.parametrize(
    ("kind", "text", "expected"),
    [
        ("msg", "geometry_msgs/msg/WrenchStampd", "did you mean geometry_msgs/msg/WrenchStamped"),
        ("msg", "nosuch_msgs/msg/Thing", "no package 'nosuch_msgs' with messages is installed"),
        ("msg", "WrenchStamped", "is malformed: expected 'package/msg/Name' or 'package/Name'"),
        ("msg", "a/b/c/d", "is malformed"),
        ("msg", "geometry_msgs/msg/", "is malformed"),
        ("msg", "geometry_msgs/foo/Wrench", "the middle part must be 'msg' or 'srv'"),
        ("msg", "std_srvs/srv/Trigger", "is a service type; a message type is needed here"),
        ("srv", "geometry_msgs/msg/Wrench", "is a message type; a service type is needed here"),
        ("srv", "std_srvs/srv/Trigge", "did you mean std_srvs/srv/Trigger"),
        ("srv", "geometry_msgs/Wrench", "package 'geometry_msgs' has no services"),
        ("msg", "os/path", "unknown message type 'os/msg/path'"),
    ],
)
def test_bad_type_names_are_one_line_errors_saying_why(kind: str, text: str, expected: str) -> None:
    resolve = message_class if kind == "msg" else service_class
    with pytest.raises(InterfaceTypeError) as info:
        resolve(text)
    assert expected in str(info.value)
    assert "\n" not in str(info.value)


# --- values -> message ---------------------------------------------------------------------


def test_nested_values_fill_a_wrench_and_the_rest_keeps_its_defaults() -> None:
    msg = _fill(
        "geometry_msgs/msg/WrenchStamped",
        "{header: {frame_id: handle}, wrench: {force: {x: 5, z: -2.5}, torque: {z: 0.25}}}",
    )
    sent = _cdr_round_trip(msg)
    force, torque = sent.wrench.force, sent.wrench.torque
    assert (force.x, force.y, force.z) == (5.0, 0.0, -2.5)
    assert isinstance(msg.wrench.force.x, float)  # the integer 5 became a float64
    assert (torque.x, torque.y, torque.z) == (0.0, 0.0, 0.25)
    assert sent.header.frame_id == "handle"
    assert (sent.header.stamp.sec, sent.header.stamp.nanosec) == (0, 0)


def test_sequences_and_fixed_arrays_get_the_containers_of_the_generated_class() -> None:
    joints = _fill(
        "sensor_msgs/msg/JointState",
        "{name: [a, b, c], position: [1, 2.5, -3], velocity: [], effort: [0.5]}",
    )
    assert isinstance(joints.position, array.array) and joints.position.typecode == "d"
    sent = _cdr_round_trip(joints)
    assert list(sent.name) == ["a", "b", "c"]
    assert list(sent.position) == [1.0, 2.5, -3.0]
    assert list(sent.velocity) == [] and list(sent.effort) == [0.5]

    camera = _fill("sensor_msgs/CameraInfo", "{k: [1, 0, 2, 0, 1, 3, 0, 0, 1], d: [0.1]}")
    assert isinstance(camera.k, np.ndarray) and camera.k.dtype == np.float64
    np.testing.assert_array_equal(_cdr_round_trip(camera).k, [1, 0, 2, 0, 1, 3, 0, 0, 1])

    data = _fill("std_msgs/msg/UInt8MultiArray", "{data: [0, 7, 255]}")
    assert list(_cdr_round_trip(data).data) == [0, 7, 255]


def test_a_sequence_of_messages_is_filled_element_by_element() -> None:
    marker = _fill(
        "visualization_msgs/msg/Marker",
        "{ns: a, points: [{x: 1.0}, {y: 2.0, z: 3}], colors: [{r: 0.5, a: 1.0}]}",
    )
    sent = _cdr_round_trip(marker)
    assert [(p.x, p.y, p.z) for p in sent.points] == [(1.0, 0.0, 0.0), (0.0, 2.0, 3.0)]
    assert sent.colors[0].r == pytest.approx(0.5) and sent.colors[0].a == 1.0
    with pytest.raises(MessageValueError, match=r"field 'points\[1\]\.y': expected a number"):
        _fill("visualization_msgs/msg/Marker", "{points: [{x: 1.0}, {y: up}]}")


def test_byte_bool_and_small_integer_fields() -> None:
    byte = _fill("std_msgs/msg/Byte", "{data: 200}")
    assert byte.data == bytes([200]) and _cdr_round_trip(byte).data == bytes([200])
    assert _fill("std_msgs/msg/Bool", "{data: true}").data is True
    assert _fill("std_msgs/msg/Int8", "{data: -128}").data == -128
    assert (
        _fill("ltsc_msgs/msg/ControllerStatus", "{mode: 2, cycles: 18446744073709551615}").cycles
        == 2**64 - 1
    )
    assert _fill("geometry_msgs/Point32", "{x: 1.5}").x == 1.5


@pytest.mark.parametrize(
    ("type_text", "values", "expected"),
    [
        (
            "geometry_msgs/msg/WrenchStamped",
            "{wrench: {forc: {x: 1.0}}}",
            "field 'wrench.forc' does not exist: geometry_msgs/msg/Wrench has the fields force, "
            "torque",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{wrench: {force: {x: five}}}",
            "field 'wrench.force.x': expected a number (float64), got text 'five'",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{wrench: {force: {x: '5'}}}",
            "field 'wrench.force.x': expected a number (float64), got text '5'",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{wrench: {force: {x: true}}}",
            "field 'wrench.force.x': expected a number (float64), got bool True",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{wrench: {force: {x: }}}",
            "field 'wrench.force.x': expected a number (float64), got no value (null)",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{wrench: 5}",
            "field 'wrench': expected a mapping of the fields of geometry_msgs/msg/Wrench, got "
            "integer 5",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{header: {frame_id: 12}}",
            "field 'header.frame_id': expected text (string), got integer 12 (quote it",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{header: {stamp: {sec: 1.5}}}",
            "field 'header.stamp.sec': expected an integer (int32), got number 1.5",
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            "{header: {stamp: {nanosec: -1}}}",
            "field 'header.stamp.nanosec': -1 is out of range for uint32 (0..4294967295)",
        ),
        (
            "ltsc_msgs/msg/ButtonState",
            "{red_pressed: 1}",
            "field 'red_pressed': expected true or false (bool)",
        ),
        ("std_msgs/msg/UInt8", "{data: 256}", "256 is out of range for uint8 (0..255)"),
        ("std_msgs/msg/Int8", "{data: -129}", "-129 is out of range for int8 (-128..127)"),
        ("std_msgs/msg/UInt64", f"{{data: {2**64}}}", "out of range for uint64"),
        ("std_msgs/msg/Float32", "{data: 1.0e+39}", "out of range for float32"),
        ("std_msgs/msg/Byte", "{data: 256}", "expected an integer 0..255 (byte)"),
        (
            "sensor_msgs/msg/JointState",
            "{position: 1.0}",
            "field 'position': expected a list (float64[]), got number 1.0",
        ),
        (
            "sensor_msgs/msg/JointState",
            "{position: [1.0, x]}",
            "field 'position[1]': expected a number (float64), got text 'x'",
        ),
        (
            "sensor_msgs/msg/CameraInfo",
            "{k: [1, 2]}",
            "field 'k': expected exactly 9 elements (float64[9]), got 2",
        ),
        ("std_msgs/msg/String", "{1: a}", "field names must be text, got 1"),
    ],
)
def test_bad_values_are_one_line_errors_naming_the_field(
    type_text: str, values: str, expected: str
) -> None:
    with pytest.raises(MessageValueError) as info:
        _fill(type_text, values)
    assert expected in str(info.value)
    assert "\n" not in str(info.value)


def test_non_finite_floats_can_be_sent_on_purpose() -> None:
    msg = _fill("geometry_msgs/msg/Vector3", "{x: .nan, y: .inf, z: -.inf}")
    sent = _cdr_round_trip(msg)
    assert math.isnan(sent.x) and sent.y == math.inf and sent.z == -math.inf


def test_header_auto_and_time_now_return_setters_for_the_publish_time() -> None:
    from builtin_interfaces.msg import Time

    msg = message_class("geometry_msgs/msg/WrenchStamped")()
    setters = set_message_fields(
        msg,
        parse_values("{header: auto, wrench: {force: {x: 1.0}}}"),
        expand_header_auto=True,
    )
    assert len(setters) == 1 and msg.header.frame_id == ""
    for setter in setters:
        setter(Time(sec=12, nanosec=34))
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 34)
    assert msg.wrench.force.x == 1.0

    stamped = message_class("std_msgs/msg/Header")()
    (setter,) = set_message_fields(stamped, {"stamp": "now"}, expand_time_now=True)
    setter(Time(sec=5))
    assert stamped.stamp.sec == 5
    # Not asked for: 'auto' and 'now' are values like any other, and wrong ones.
    with pytest.raises(MessageValueError, match="field 'header': expected a mapping"):
        set_message_fields(msg, {"header": "auto"})
    with pytest.raises(MessageValueError, match="field 'stamp': expected a mapping"):
        set_message_fields(stamped, {"stamp": "now"})


def test_service_requests_fill_like_messages() -> None:
    from ltsc_msgs.srv import PressButton, SetConfiguration

    request = PressButton.Request()
    set_message_fields(request, parse_values("{button: 1}"))
    assert request.button == PressButton.Request.GREEN
    config = SetConfiguration.Request()
    set_message_fields(config, parse_values("{name: [j1, j2], position: [0.1, -0.2]}"))
    assert list(config.position) == [0.1, -0.2]
    with pytest.raises(MessageValueError, match="field 'mode' does not exist"):
        set_message_fields(PressButton.Request(), {"mode": 1})


class _Bounded:
    """A class shaped like a generated message with bounded members (common_interfaces has
    none): the two things the converter reads, ``get_fields_and_field_types()`` and
    ``SLOT_TYPES``."""

    SLOT_TYPES = (
        rosidl.BoundedString(4),
        rosidl.BoundedSequence(rosidl.BasicType("double"), 3),
        rosidl.UnboundedSequence(rosidl.BoundedString(2)),
    )

    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]:
        return {
            "label": "string<=4",
            "values": "sequence<double, 3>",
            "tags": "sequence<string<=2>>",
        }

    def __init__(self) -> None:
        self.label = ""
        self.values = array.array("d")
        self.tags: list[str] = []


def test_bounds_of_strings_and_sequences_are_checked() -> None:
    msg = _Bounded()
    set_message_fields(msg, {"label": "abcd", "values": [1, 2, 3], "tags": ["ab"]})
    assert msg.values == array.array("d", [1, 2, 3])
    for values, expected in (
        ({"label": "abcde"}, "field 'label': at most 4 characters (string<=4), got 5"),
        ({"values": [1, 2, 3, 4]}, "field 'values': at most 3 elements (float64[<=3]), got 4"),
        ({"tags": ["abc"]}, "field 'tags[0]': at most 2 characters (string<=2), got 3"),
    ):
        with pytest.raises(MessageValueError) as info:
            set_message_fields(_Bounded(), values)
        assert expected in str(info.value)
    assert [slot_type_name(s) for s in _Bounded.SLOT_TYPES] == [
        "string<=4",
        "float64[<=3]",
        "string<=2[]",
    ]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("{a: [", "bad YAML at line 1, column 6"),
        ("{a: 1", "bad YAML"),
        ("[1, 2]", "the values must be a YAML mapping of field names"),
        ("5.0", "the values must be a YAML mapping of field names"),
    ],
)
def test_bad_yaml_is_a_one_line_error(text: str, expected: str) -> None:
    with pytest.raises(MessageValueError) as info:
        parse_values(text)
    assert expected in str(info.value) and "\n" not in str(info.value)


def test_empty_values_mean_the_defaults() -> None:
    assert parse_values("") == {} and parse_values("{}") == {} and parse_values(None) == {}
    assert parse_values("data: 1") == {"data": 1}  # ros2's block form works too


# --- message -> YAML -----------------------------------------------------------------------


def test_echo_yaml_is_what_ros2_topic_echo_prints() -> None:
    msg = _fill(
        "geometry_msgs/msg/WrenchStamped",
        "{header: {stamp: {sec: 3, nanosec: 4}, frame_id: handle}, wrench: {force: {x: 5.0}}}",
    )
    assert message_to_yaml(msg) == (
        "header:\n"
        "  stamp:\n"
        "    sec: 3\n"
        "    nanosec: 4\n"
        "  frame_id: handle\n"
        "wrench:\n"
        "  force:\n"
        "    x: 5.0\n"
        "    y: 0.0\n"
        "    z: 0.0\n"
        "  torque:\n"
        "    x: 0.0\n"
        "    y: 0.0\n"
        "    z: 0.0\n"
    )
    joints = _fill("sensor_msgs/JointState", "{name: [j1], position: [0.5, 1.0]}")
    assert "name:\n- j1\nposition:\n- 0.5\n- 1.0\nvelocity: []\neffort: []\n" in (
        message_to_yaml(joints)
    )
    assert message_to_yaml(service_class("std_srvs/srv/Trigger").Response()) == (
        "success: false\nmessage: ''\n"
    )
    assert message_to_yaml(msg, flow_style=True).startswith("{header: {stamp: {sec: 3")


def test_truncation_and_the_no_arr_no_str_options() -> None:
    joints = _fill("sensor_msgs/JointState", "{name: [abcdef], position: [1, 2, 3, 4]}")
    short = message_to_dict(joints, truncate_length=2)
    assert short["position"] == [1.0, 2.0, "..."] and short["name"] == ["ab..."]
    described = message_to_dict(joints, no_arr=True)
    assert described["position"] == "<sequence type: float64[], length: 4>"
    camera = message_to_dict(message_class("sensor_msgs/CameraInfo")(), no_arr=True)
    assert camera["k"] == "<array type: float64[9]>"
    header = message_to_dict(joints, no_str=True)["header"]
    assert header["frame_id"] == "<string length: 0>"


def _random_value(slot: Any, rng: random.Random) -> Any:
    """A random value that fits ``slot``, built from the rosidl types independently of the
    converter (for the round trip)."""
    if isinstance(slot, rosidl.BasicType):
        name = slot.typename
        if name == "boolean":
            return rng.random() < 0.5
        if name in ("float", "double"):
            return (
                float(np.float32(rng.uniform(-1e3, 1e3)))
                if name == "float"
                else rng.uniform(-1e6, 1e6)
            )
        if name == "octet":
            return rng.randrange(256)
        bits = int("".join(c for c in name if c.isdigit()) or 8)
        low, high = (
            (0, 2**bits - 1)
            if name.startswith("uint")
            else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
        )
        return rng.randint(low, high)
    if isinstance(slot, rosidl.AbstractGenericString):
        return "".join(rng.choice("abc xyz:'\"-") for _ in range(rng.randrange(6)))
    if isinstance(slot, rosidl.NamespacedType):
        import importlib

        cls = getattr(importlib.import_module(".".join(slot.namespaces)), slot.name)
        return {name: _random_value(sub, rng) for name, sub in fields_of(cls)}
    if isinstance(slot, rosidl.Array):
        return [_random_value(slot.value_type, rng) for _ in range(slot.size)]
    return [_random_value(slot.value_type, rng) for _ in range(rng.randrange(4))]


@pytest.mark.parametrize(
    "type_text",
    [
        "geometry_msgs/msg/WrenchStamped",
        "geometry_msgs/msg/PoseStamped",
        "sensor_msgs/msg/JointState",
        "sensor_msgs/msg/CameraInfo",
        "visualization_msgs/msg/Marker",
        "diagnostic_msgs/msg/DiagnosticArray",
        "std_msgs/msg/ByteMultiArray",
        "ltsc_msgs/msg/ControllerStatus",
        "ltsc_msgs/msg/RecordedPoseArray",
    ],
)
def test_random_values_survive_yaml_cdr_and_echo_unchanged(type_text: str) -> None:
    """values → YAML text → message → CDR → message → the YAML echo prints → values."""
    rng = random.Random(type_text)
    cls = message_class(type_text)
    for _ in range(5):
        values = {name: _random_value(slot, rng) for name, slot in fields_of(cls)}
        msg = cls()
        set_message_fields(msg, parse_values(yaml.safe_dump(values)))
        echoed = yaml.safe_load(message_to_yaml(_cdr_round_trip(msg), truncate_length=None))
        assert echoed == values


def test_field_selection_as_echo_field_does_it() -> None:
    msg = _fill("geometry_msgs/msg/WrenchStamped", "{wrench: {force: {x: 5.0}}}")
    force = field_value(msg, "wrench.force")
    assert value_to_yaml(force, field_slot(msg, "wrench.force")) == "x: 5.0\ny: 0.0\nz: 0.0\n"
    assert (
        value_to_yaml(field_value(msg, "wrench.force.x"), field_slot(msg, "wrench.force.x"))
        == "5.0\n"
    )
    joints = _fill("sensor_msgs/JointState", "{position: [1, 2]}")
    assert value_to_yaml(joints.position, field_slot(joints, "position")) == "- 1.0\n- 2.0\n"
    for bad, expected in (
        ("wrench.forc", "wrench has no field 'forc' (its fields: force, torque)"),
        ("wrench.force.x.y", "wrench.force.x is not a message"),
        ("..", "invalid field '..'"),
    ):
        with pytest.raises(MessageValueError) as info:
            field_value(msg, bad)
        assert expected in str(info.value)
