"""The browser GUI's parts that need no browser: the port check, the status table, and the
node's clear error when its port is taken."""

from __future__ import annotations

import os
import random
import socket
import subprocess
import sys

import pytest
from ltsc_gui_bridge.markers import StatusView
from ltsc_gui_bridge.web_gui import GuiStartError, check_port_free, status_markdown


def test_port_in_use_is_a_clear_error():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(GuiStartError, match=rf"gui_port: cannot listen on 127.0.0.1:{port}"):
            check_port_free("127.0.0.1", port)
    check_port_free("127.0.0.1", port)  # free again
    check_port_free("127.0.0.1", 0)  # 0: any free port


def test_unknown_host_is_a_clear_error():
    with pytest.raises(GuiStartError, match="gui_host"):
        check_port_free("no-such-host.invalid", 8080)


def test_status_table_rows():
    table = status_markdown(
        StatusView(
            controller_alive=True,
            mode=2,
            recorded_count=5,
            workspace_limit=True,
            input_stale=True,
            target_reached=True,
            buttons_known=True,
            green_pressed=True,
            green_presses=3,
            loop_rate_hz=999.7,
            period_p99_ms=1.07,
        )
    )
    assert "| Mode | learned task space control |" in table
    assert "| Green button | pressed (3×) |" in table
    assert "| Recorded poses | 5 |" in table
    assert "| Limit | **work-space** |" in table
    assert "| Input | **stale** |" in table
    assert "| Target | **reached** |" in table
    assert "| Loop | 1000 Hz (p99 1.07 ms) |" in table
    assert "no status" in status_markdown(StatusView(controller_alive=False))


def test_status_table_flags_a_scenario_that_is_not_the_one_drawn():
    status = StatusView(controller_alive=True, scenario="my_task")
    assert "| Scenario | my\\_task |" in status_markdown(status, drawn_scenario="my_task")
    flagged = status_markdown(status, drawn_scenario="paper")
    assert "| Scenario | my\\_task (**drawn: paper**) |" in flagged
    none = status_markdown(StatusView(controller_alive=True), drawn_scenario="")
    assert "| Scenario | none |" in none


@pytest.mark.ros
def test_node_exits_with_a_clear_message_when_its_port_is_taken():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(100, 200)))
        result = subprocess.run(
            [
                sys.executable,
                "-m",
                "ltsc_gui_bridge.gui_bridge_node",
                "--ros-args",
                "-r",
                f"__ns:=/gui_port_test_{os.getpid()}",
                "-p",
                f"gui_port:={port}",
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert result.returncode == 2, result.stderr  # the start-up error status of ltsc nodes
    assert f"gui_bridge: cannot start: gui_port: cannot listen on 127.0.0.1:{port}" in (
        result.stderr
    )


def test_messages_are_shown_literally_in_markdown():
    from ltsc_gui_bridge.web_gui import markdown_escape

    escaped = markdown_escape("save records: 2 records, /tmp/a_b/*x*.yaml [1]")
    assert escaped == r"save records: 2 records, /tmp/a\_b/\*x\*\.yaml \[1\]"
