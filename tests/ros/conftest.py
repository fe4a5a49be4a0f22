"""Fixtures of the ROS tests: one graph of node processes per test module (see ros_graph.py).

On a failure in a module, the output of that module's node processes is printed.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from ros_graph import RosGraph


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()  # type: ignore[attr-defined]
    if report.failed:
        graph = getattr(item.module, "_ros_graph", None)
        if graph is not None:
            graph.failed = True


@pytest.fixture(scope="module")
def ros_graph(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[RosGraph]:
    """An empty graph for the module: add nodes, start them, use ``graph.client``."""
    name = request.module.__name__.rsplit(".", 1)[-1].removeprefix("test_")
    graph = RosGraph(name, tmp_path_factory.mktemp(f"ros_{name}"))
    request.module._ros_graph = graph
    try:
        yield graph
    finally:
        graph.close()
