"""``ltsc topic`` / ``ltsc service`` without a graph: arguments as ros2cli takes them, QoS
choices, the hz statistics, and bad input as one-line errors with exit status 2 (raised
before any node exists; the commands over DDS are in tests/ros/test_ltsc_topic_service.py)."""

from __future__ import annotations

import argparse
import types

import numpy as np
import pytest
from ltsc_control.cli.main import build_parser, main
from ltsc_control.cli.ros_cli_node import (
    QOS_DURABILITY,
    QOS_HISTORY,
    QOS_PROFILES,
    QOS_RELIABILITY,
    QosOptions,
    hidden,
    similar_names,
    subscription_qos_for_publishers,
)
from ltsc_control.cli.topic import rate_statistics


def _parse(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


def test_qos_choices_are_rclpys_short_keys() -> None:
    from rclpy import qos

    assert set(QOS_PROFILES) == set(qos.QoSPresetProfiles.short_keys())
    assert set(QOS_RELIABILITY) == set(qos.QoSReliabilityPolicy.short_keys())
    assert set(QOS_DURABILITY) == set(qos.QoSDurabilityPolicy.short_keys())
    assert set(QOS_HISTORY) == set(qos.QoSHistoryPolicy.short_keys())


def test_pub_takes_ros2_topic_pubs_arguments() -> None:
    args = _parse(
        "topic",
        "pub",
        "/ltsc/handle/applied_wrench",
        "geometry_msgs/msg/WrenchStamped",
        "{wrench: {force: {x: 5.0}}}",
        "--rate",
        "100",
    )
    assert (args.topic_name, args.message_type) == (
        "/ltsc/handle/applied_wrench",
        "geometry_msgs/msg/WrenchStamped",
    )
    assert args.values == "{wrench: {force: {x: 5.0}}}"
    assert (args.rate, args.times, args.once, args.qos_profile) == (100.0, 0, False, "default")
    short = _parse("topic", "pub", "/t", "std_msgs/String", "-1", "-r", "5", "-p", "0")
    assert short.once and short.rate == 5.0 and short.print == 0 and short.values == "{}"
    times = _parse("topic", "pub", "/t", "std_msgs/String", "data: hi", "-t", "3", "-w", "2")
    assert times.times == 3 and times.wait_matching_subscriptions == 2
    qos = _parse(
        "topic", "pub", "/t", "std_msgs/String", "--qos-reliability", "best_effort",
        "--qos-durability", "transient_local", "--qos-depth", "1",
    )  # fmt: skip
    assert (qos.qos_reliability, qos.qos_durability, qos.qos_depth) == (
        "best_effort",
        "transient_local",
        1,
    )
    with pytest.raises(SystemExit):
        _parse("topic", "pub", "/t", "std_msgs/String", "-1", "-t", "2")  # exclusive, as ros2
    with pytest.raises(SystemExit):
        _parse("topic", "pub", "/t", "std_msgs/String", "--rate", "0")


def test_echo_list_and_call_take_ros2s_arguments() -> None:
    echo = _parse("topic", "echo", "/ltsc/status", "--once", "--field", "mode")
    assert echo.once and echo.field == "mode" and echo.message_type is None
    assert echo.qos_profile == "sensor_data" and echo.truncate_length == 128
    typed = _parse("topic", "echo", "/t", "geometry_msgs/WrenchStamped", "--timeout", "2", "-f")
    assert typed.message_type == "geometry_msgs/WrenchStamped" and typed.full_length
    assert _parse("topic", "list", "-t").show_types
    assert _parse("service", "list", "-t").show_types
    call = _parse(
        "service", "call", "/ltsc/handle/press", "ltsc_msgs/srv/PressButton", "{button: 1}"
    )
    assert (call.service_name, call.service_type, call.values) == (
        "/ltsc/handle/press",
        "ltsc_msgs/srv/PressButton",
        "{button: 1}",
    )
    assert _parse("service", "call", "/x", "std_srvs/srv/Trigger").values == "{}"


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (
            ["topic", "pub", "/t", "geometry_msgs/msg/WrenchStampd", "{}"],
            "ltsc topic pub: error: unknown message type 'geometry_msgs/msg/WrenchStampd': "
            "package 'geometry_msgs' has no message 'WrenchStampd'; did you mean "
            "geometry_msgs/msg/WrenchStamped",
        ),
        (
            ["topic", "pub", "/t", "geometry_msgs/msg/WrenchStamped", "{wrench: {force: {x: 5.0}"],
            "ltsc topic pub: error: bad YAML",
        ),
        (
            ["topic", "pub", "/t", "geometry_msgs/msg/WrenchStamped", "{wrench: {force: {w: 5}}}"],
            "ltsc topic pub: error: field 'wrench.force.w' does not exist: "
            "geometry_msgs/msg/Vector3 has the fields x, y, z",
        ),
        (
            ["topic", "pub", "/t", "geometry_msgs/WrenchStamped", "{wrench: {force: {x: high}}}"],
            "ltsc topic pub: error: field 'wrench.force.x': expected a number (float64), got "
            "text 'high'",
        ),
        (
            ["topic", "echo", "/t", "geometry_msgs/msg/Wrench", "--field", "force.w"],
            "ltsc topic echo: error: invalid field 'force.w': force has no field 'w'",
        ),
        (
            ["topic", "echo", "/t", "std_srvs/srv/Trigger"],
            "ltsc topic echo: error: 'std_srvs/srv/Trigger' is a service type",
        ),
        (
            ["service", "call", "/ltsc/handle/press", "ltsc_msgs/srv/PressButton", "{button: 3.5}"],
            "ltsc service call: error: field 'button': expected an integer (uint8), got number 3.5",
        ),
        (
            ["service", "call", "/ltsc/handle/press", "ltsc_msgs/srv/PressButton", "[1]"],
            "ltsc service call: error: the values must be a YAML mapping of field names",
        ),
        (
            ["service", "call", "/x", "ltsc_msgs/msg/ButtonState"],
            "ltsc service call: error: 'ltsc_msgs/msg/ButtonState' is a message type",
        ),
        (
            ["service", "call", "/x", "nosuch_srvs/srv/Go"],
            "ltsc service call: error: unknown service type 'nosuch_srvs/srv/Go': no package",
        ),
    ],
)
def test_bad_input_is_one_line_on_stderr_and_exit_status_2(
    argv: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(expected), captured.err
    assert captured.err.count("\n") == 1 and captured.out == ""


def test_pub_reads_the_values_from_stdin_and_checks_them(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import io

    monkeypatch.setattr("sys.stdin", io.StringIO("wrench:\n  force:\n    q: 1\n"))
    assert main(["topic", "pub", "/t", "geometry_msgs/WrenchStamped", "--stdin"]) == 2
    assert "field 'wrench.force.q' does not exist" in capsys.readouterr().err


def test_qos_options_build_ros2clis_profiles() -> None:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    default = QosOptions(profile="default").profile_object()
    assert (default.reliability, default.durability, default.depth) == (
        ReliabilityPolicy.RELIABLE,
        DurabilityPolicy.VOLATILE,
        10,
    )
    latched = QosOptions(
        profile="sensor_data", reliability="reliable", durability="transient_local", depth=0
    )
    profile = latched.profile_object()
    assert profile.reliability == ReliabilityPolicy.RELIABLE
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert profile.depth == 5  # depth 0 keeps the profile's
    keep_all = QosOptions(profile="default", history="keep_all").profile_object()
    assert keep_all.history == HistoryPolicy.KEEP_ALL
    assert latched.overridden and not QosOptions(profile="default").overridden


def _publisher(reliability: object, durability: object) -> object:
    from rclpy.qos import QoSProfile

    return types.SimpleNamespace(
        qos_profile=QoSProfile(depth=10, reliability=reliability, durability=durability)
    )


def test_echo_subscribes_so_that_it_matches_every_publisher() -> None:
    from rclpy.qos import DurabilityPolicy as D
    from rclpy.qos import ReliabilityPolicy as R

    sensor = QosOptions(profile="sensor_data")
    reliable_latched = [_publisher(R.RELIABLE, D.TRANSIENT_LOCAL)] * 2
    chosen = subscription_qos_for_publishers(sensor, reliable_latched)
    assert (chosen.reliability, chosen.durability) == (R.RELIABLE, D.TRANSIENT_LOCAL)
    mixed = [_publisher(R.RELIABLE, D.TRANSIENT_LOCAL), _publisher(R.BEST_EFFORT, D.VOLATILE)]
    chosen = subscription_qos_for_publishers(sensor, mixed)
    assert (chosen.reliability, chosen.durability) == (R.BEST_EFFORT, D.VOLATILE)
    none = subscription_qos_for_publishers(sensor, [])
    assert none.reliability == R.BEST_EFFORT  # the sensor_data profile as it is
    forced = QosOptions(profile="sensor_data", reliability="best_effort")
    assert subscription_qos_for_publishers(forced, reliable_latched).durability == D.VOLATILE


def test_rate_statistics_are_those_of_the_intervals() -> None:
    rng = np.random.default_rng(3)
    arrivals = np.cumsum(rng.uniform(0.009, 0.011, size=200) * 1e9).astype(np.int64)
    stats = rate_statistics(arrivals.tolist())
    assert stats is not None
    intervals = np.diff(arrivals) / 1e9
    assert stats.rate_hz == pytest.approx(1.0 / intervals.mean())
    assert stats.min_s == pytest.approx(intervals.min())
    assert stats.max_s == pytest.approx(intervals.max())
    assert stats.std_s == pytest.approx(intervals.std())
    assert stats.window == 200
    assert stats.line().startswith(f"average rate: {1.0 / intervals.mean():.3f}\n\tmin: ")
    assert rate_statistics([5]) is None


def test_names_without_their_namespace_are_recognised() -> None:
    known = ["/ltsc/handle/press", "/ltsc/controller/set_mode", "/other/press"]
    assert similar_names("/handle/press", known) == ["/ltsc/handle/press"]
    assert similar_names("/ltsc/handle/press", known) == []
    assert hidden("/_ltsc_cli_12/get_type_description") and hidden("/a/_private")
    assert not hidden("/ltsc/handle/wrench")


def test_help_lists_topic_and_service(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "topic" in text and "service" in text
