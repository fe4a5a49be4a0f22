"""Helpers of the browser tests: a free port, the 3D canvas box and the page's camera.

The virtual handle's gizmo is a three.js object: a test finds its arrows on the screen by
projecting base-frame points through the camera the page opens with (web_gui.CAMERA_*).
"""

from __future__ import annotations

import math
import socket
from typing import Any

import numpy as np
from ltsc_gui_bridge.web_gui import CAMERA_FOV, CAMERA_LOOK_AT, CAMERA_POSITION

PAGE_TIMEOUT = 120.0  # s: the longest a page action may take (software WebGL, shared 2 cores)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def canvas_box(page: Any) -> dict[str, float]:
    """The visible 3D canvas in page pixels (x, y, width, height)."""
    box: dict[str, float] = page.evaluate(
        "() => { const c = [...document.querySelectorAll('canvas')]"
        ".filter(c => c.width > 0 && c.height > 0)"
        ".sort((a, b) => b.width * b.height - a.width * a.height)[0];"
        " return c.getBoundingClientRect().toJSON(); }"
    )
    return box


def project(point: Any, box: dict[str, float]) -> np.ndarray:
    """Page pixel of a base-frame point seen through the GUI's initial camera (z up)."""
    eye, look_at = np.array(CAMERA_POSITION), np.array(CAMERA_LOOK_AT)
    forward = (look_at - eye) / np.linalg.norm(look_at - eye)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.asarray(point, dtype=np.float64) - eye
    depth = d @ forward
    tan = math.tan(CAMERA_FOV / 2)
    nx = (d @ right) / (depth * tan * box["width"] / box["height"])
    ny = (d @ up) / (depth * tan)
    return np.array(
        [box["x"] + (nx + 1) / 2 * box["width"], box["y"] + (1 - ny) / 2 * box["height"]]
    )
