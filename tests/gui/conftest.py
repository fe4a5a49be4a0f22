"""Fixtures of the GUI tests: the node graph of tests/ros (ros_graph.py) and headless Chromium.

The browser is Debian's Chromium (``make browser``) driven by Playwright; nothing is
downloaded. On a failure in a module, the output of that module's node processes is printed.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros"))
from ros_graph import RosGraph

CHROMIUM = Path("/usr/bin/chromium")
# Software WebGL (SwiftShader) and no background traffic: this machine reaches no network.
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 1280, "height": 800}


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


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """Headless Chromium (Playwright) with a fresh profile; closed after the module."""
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} not found: install Debian's chromium (make browser)")
    from playwright.sync_api import sync_playwright

    profile = tmp_path_factory.mktemp("chromium_profile")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(profile),
            executable_path=str(CHROMIUM),
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport=VIEWPORT,
        )
        try:
            yield context
        finally:
            context.close()
