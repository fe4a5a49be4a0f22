"""Errors of ``ltsc topic`` and ``ltsc service``: one line on stderr, exit status 2.

These tools depend only on rclpy, the message packages, PyYAML and the standard library (they
will move with the ``ltsc`` command to a bringup package), so their errors have their own root
here; ``ltsc_control.cli.main`` prints them like every other ``ltsc`` error.
"""

from __future__ import annotations


class RosToolError(Exception):
    """Root of the errors of the ros2cli-like tools (``ltsc topic``, ``ltsc service``)."""


class InterfaceTypeError(RosToolError):
    """A message or service type name that is malformed or names no installed interface."""


class MessageValueError(RosToolError, ValueError):
    """Values that do not fit a message: bad YAML, an unknown field, a value of the wrong
    type or out of range. The message names the field (``wrench.force.x``, ``position[2]``)."""


class GraphError(RosToolError):
    """The ROS graph does not have what was asked for in time (a topic, a service, a reply)."""


class RosNameError(RosToolError):
    """A topic or service name that is not a valid ROS name."""
