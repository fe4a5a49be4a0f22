"""Fixtures of the ROS tests: one graph of node processes per test module (see ros_graph.py).

On a failure in a module, the output of that module's node processes is printed.
"""

from __future__ import annotations

from ros_graph import pytest_runtest_makereport, ros_graph

__all__ = ["pytest_runtest_makereport", "ros_graph"]
