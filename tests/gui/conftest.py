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
from ros_graph import RosGraph, pytest_runtest_makereport, ros_graph

__all__ = ["RosGraph", "pytest_runtest_makereport", "ros_graph"]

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
