"""The virtual handle's spring (displacement → wrench) and its grip state."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from ltsc_control.core.rotations import rpy_to_rotation
from ltsc_gui_bridge.virtual_handle import HandleGrip, HandleSpring

REST = (0.3, -0.6, 0.35)


def _at(dx: float, dy: float, dz: float) -> np.ndarray:
    """A point displaced from the rest position (m)."""
    return np.asarray(REST) + np.array([dx, dy, dz])


def _spring(rpy=(0.0, 0.0, 0.0), **overrides):
    values = dict(
        stiffness=250.0,
        torque_stiffness=3.0,
        max_force=60.0,
        max_torque=3.0,
        rest_position=REST,
        rest_rpy=rpy,
    )
    values.update(overrides)
    return HandleSpring.create(**values)


def test_displacement_gives_a_spring_force_in_the_dragged_direction():
    spring = _spring()
    wrench = spring.wrench(_at(0.04, 0.0, -0.02), np.eye(3))
    assert wrench[:3] == pytest.approx([10.0, 0.0, -5.0])  # 250 N/m · (0.04, 0, −0.02) m
    assert wrench[3:] == pytest.approx(0.0)


def test_at_rest_the_wrench_is_zero():
    spring = _spring(rpy=(0.1, -0.2, 0.3))
    assert spring.wrench_from_wxyz(REST, spring.rest_wxyz) == pytest.approx(np.zeros(6), abs=1e-12)


def test_rotation_gives_a_torque_about_the_rotation_axis():
    spring = _spring()
    angle = 0.2
    wxyz = (np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2))  # about z
    wrench = spring.wrench_from_wxyz(REST, wxyz)
    assert wrench[:3] == pytest.approx(0.0)
    assert wrench[3:] == pytest.approx([0.0, 0.0, 3.0 * angle])


def test_force_is_expressed_in_the_handle_frame():
    spring = _spring(rpy=(0.0, 0.0, np.pi / 2))  # handle x = base y
    wrench = spring.wrench(_at(0.0, 0.04, 0.0), spring.rest_rotation)
    assert wrench[:3] == pytest.approx([10.0, 0.0, 0.0], abs=1e-9)


def test_force_and_torque_norms_are_capped_keeping_the_direction():
    spring = _spring(max_force=20.0, max_torque=0.5)
    wrench = spring.wrench(_at(0.3, 0.4, 0.0), rpy_to_rotation((0.0, 0.0, 1.0)))
    assert np.linalg.norm(wrench[:3]) == pytest.approx(20.0)
    assert wrench[:3] / 20.0 == pytest.approx([0.6, 0.8, 0.0])
    assert wrench[3:] == pytest.approx([0.0, 0.0, 0.5])


def test_a_non_finite_pose_pushes_nothing():
    spring = _spring()
    assert not spring.wrench([np.nan, 0.0, 0.0], np.eye(3)).any()
    assert not spring.wrench_from_wxyz(REST, (0.0, 0.0, 0.0, 0.0)).any()
    assert not spring.wrench_from_wxyz(REST, (np.inf, 0.0, 0.0, 0.0)).any()


def test_grip_reports_held_pose_then_one_release():
    spring = _spring()
    grip = HandleGrip(spring.rest_position, spring.rest_wxyz)
    assert not grip.snapshot().held
    grip.grab(_at(0.01, 0.0, 0.0), spring.rest_wxyz, client_id=7)
    grip.move(_at(0.05, 0.0, 0.0), spring.rest_wxyz)
    held = grip.snapshot()
    assert held.held and held.position == pytest.approx(_at(0.05, 0.0, 0.0))
    assert not held.released
    assert not grip.release_client(8)  # another browser does not hold it
    assert grip.release_client(7)
    released = grip.snapshot()
    assert not released.held and released.released
    assert released.position == pytest.approx(REST)
    assert not grip.snapshot().released  # reported once
    grip.move(_at(0.1, 0.0, 0.0), spring.rest_wxyz)  # moves after release: ignored
    assert grip.snapshot().position == pytest.approx(REST)


def test_grip_is_safe_across_threads():
    spring = _spring()
    grip = HandleGrip(spring.rest_position, spring.rest_wxyz)
    grip.grab(REST, spring.rest_wxyz, client_id=1)

    def mover(offset: float) -> None:
        for k in range(500):
            grip.move(_at(offset * k, 0.0, 0.0), spring.rest_wxyz)

    threads = [threading.Thread(target=mover, args=(d,)) for d in (1e-4, 2e-4)]
    for t in threads:
        t.start()
    for _ in range(500):
        snap = grip.snapshot()
        assert snap.position.shape == (3,) and snap.wxyz.shape == (4,)
    for t in threads:
        t.join()
