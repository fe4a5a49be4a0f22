"""Force → twist: gains in the paper's units, norm saturation keeping direction, handle frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ltsc_control.core.errors import NonFiniteInputError, ParameterError
from ltsc_control.core.params import describe, from_mapping, to_mapping
from ltsc_control.core.twist import TwistParams, saturate_norm, wrench_to_twist

DEFAULT = TwistParams()
C_P = 1.4e-3  # m/(N·s): 1.4 mm/(N·s)
C_O = math.pi / 180.0  # rad/(N·m·s): 1.0 °/(N·m·s)


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_defaults_are_the_method_numbers_in_si() -> None:
    assert DEFAULT.force_gain_mm_per_n_s == 1.4
    assert DEFAULT.torque_gain_deg_per_n_m_s == 1.0
    assert DEFAULT.force_gain == pytest.approx(C_P, rel=1e-15)
    assert DEFAULT.torque_gain == pytest.approx(C_O, rel=1e-15)
    assert DEFAULT.max_linear_speed == 0.035
    assert DEFAULT.max_angular_speed == 0.026
    assert DEFAULT.handle_rotation_rpy == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(DEFAULT.handle_rotation, np.eye(3))


def test_gains_below_saturation() -> None:
    wrench = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    twist = wrench_to_twist(wrench, DEFAULT)
    np.testing.assert_allclose(twist[:3], C_P * wrench[:3], rtol=1e-14)
    np.testing.assert_allclose(twist[3:], C_O * wrench[3:], rtol=1e-14)
    # 10 N gives 14 mm/s; 1 N·m gives 1 °/s.
    np.testing.assert_allclose(wrench_to_twist([10, 0, 0, 0, 0, 1], DEFAULT)[[0, 5]], [0.014, C_O])


def test_linear_saturation_keeps_direction() -> None:
    twist = wrench_to_twist([30.0, 40.0, 0.0, 0.0, 0.0, 0.0], DEFAULT)  # 50 N → 70 mm/s
    assert np.linalg.norm(twist[:3]) == pytest.approx(0.035, rel=1e-14)
    np.testing.assert_allclose(twist[:3] / 0.035, [0.6, 0.8, 0.0], rtol=1e-14)
    np.testing.assert_array_equal(twist[3:], 0.0)


def test_angular_saturation_keeps_direction_and_parts_are_independent() -> None:
    twist = wrench_to_twist([1.0, 0.0, 0.0, 0.0, -3.0, 4.0], DEFAULT)  # 5 N·m → 5 °/s
    assert np.linalg.norm(twist[3:]) == pytest.approx(0.026, rel=1e-14)
    np.testing.assert_allclose(twist[3:] / 0.026, [0.0, -0.6, 0.8], rtol=1e-14)
    np.testing.assert_allclose(twist[:3], [C_P, 0.0, 0.0], rtol=1e-14)  # unsaturated


def test_exactly_at_the_limit_is_not_scaled() -> None:
    twist = wrench_to_twist([0.035 / C_P, 0, 0, 0, 0, 0], DEFAULT)
    assert twist[0] == pytest.approx(0.035, rel=1e-15)


def test_handle_rotation_to_base_frame() -> None:
    params = TwistParams(handle_rotation_rpy=(0.0, 0.0, math.pi / 2))
    twist = wrench_to_twist([1.0, 0.0, 0.0, 0.0, 0.0, 0.0], params)  # handle x = base y
    np.testing.assert_allclose(twist[:3], [0.0, C_P, 0.0], atol=1e-17)
    twist = wrench_to_twist([0.0, 0.0, 0.0, 0.0, 1.0, 0.0], params)  # handle y = base −x
    np.testing.assert_allclose(twist[3:], [-C_O, 0.0, 0.0], atol=1e-17)


def test_handle_rotation_is_roll_pitch_yaw_about_fixed_axes() -> None:
    roll, pitch, yaw = 0.3, -0.4, 1.1
    params = TwistParams(handle_rotation_rpy=(roll, pitch, yaw))
    R = rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)
    np.testing.assert_allclose(params.handle_rotation, R, atol=1e-15)
    wrench = np.array([2.0, -1.0, 0.5, 0.2, 0.1, -0.1])
    twist = wrench_to_twist(wrench, params)
    np.testing.assert_allclose(twist[:3], C_P * R @ wrench[:3], atol=1e-17)
    np.testing.assert_allclose(twist[3:], C_O * R @ wrench[3:], atol=1e-17)
    # Rotation happens before saturation: the saturated twist points along R f.
    big = wrench_to_twist([100.0, 0, 0, 0, 0, 0], params)
    np.testing.assert_allclose(big[:3], 0.035 * R[:, 0], atol=1e-15)


@pytest.mark.parametrize(
    "wrench",
    [
        [1e308, 1e308, -1e308, 0.0, 0.0, 0.0],
        [1e308, 0.0, 0.0, 1e308, 1e308, 1e308],
        [1e308, 0.0, 0.0, 0.5, 0.0, 0.0],
        [-1.7e308, 1e-300, 0.0, -1e300, 0.0, 1e300],
    ],
)
def test_huge_finite_wrenches_saturate_without_overflow(wrench: list[float]) -> None:
    params = TwistParams(handle_rotation_rpy=(0.2, 0.1, -0.3))
    twist = wrench_to_twist(wrench, params)
    assert np.isfinite(twist).all()
    assert np.linalg.norm(twist[:3]) <= 0.035 * (1 + 1e-12)
    assert np.linalg.norm(twist[3:]) <= 0.026 * (1 + 1e-12)
    w = np.asarray(wrench)
    for part, limit, gain in ((slice(0, 3), 0.035, C_P), (slice(3, 6), 0.026, C_O)):
        scale = np.max(np.abs(w[part]))
        if scale == 0.0:
            expected = np.zeros(3)
        elif scale < 1e100:  # an ordinary part: c R w, saturated only if needed
            expected = gain * params.handle_rotation @ w[part]
            expected *= min(1.0, limit / np.linalg.norm(expected))
        else:
            direction = params.handle_rotation @ (w[part] / scale)
            expected = direction / np.linalg.norm(direction) * limit
        np.testing.assert_allclose(twist[part], expected, rtol=1e-12, atol=1e-300)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=6, max_size=6),
    st.tuples(*(st.floats(-math.pi, math.pi) for _ in range(3))),
)
def test_twist_is_bounded_and_parallel_to_the_rotated_wrench(
    wrench: list[float], rpy: tuple[float, float, float]
) -> None:
    params = TwistParams(handle_rotation_rpy=rpy)
    twist = wrench_to_twist(wrench, params)
    assert np.isfinite(twist).all()
    assert np.linalg.norm(twist[:3]) <= params.max_linear_speed * (1 + 1e-12)
    assert np.linalg.norm(twist[3:]) <= params.max_angular_speed * (1 + 1e-12)
    w = np.asarray(wrench)
    for part in (slice(0, 3), slice(3, 6)):
        scale = np.max(np.abs(w[part]))
        if scale == 0.0:
            np.testing.assert_array_equal(twist[part], 0.0)
            continue
        direction = params.handle_rotation @ (w[part] / scale)
        cross = np.cross(twist[part], direction)
        assert np.linalg.norm(cross) <= 1e-9 * np.linalg.norm(twist[part]) + 1e-300
        assert float(twist[part] @ direction) >= 0.0


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_wrench_raises(value: float) -> None:
    with pytest.raises(NonFiniteInputError, match="wrench"):
        wrench_to_twist([0.0, value, 0.0, 0.0, 0.0, 0.0], DEFAULT)


def test_wrong_shape_raises() -> None:
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        wrench_to_twist([0.0] * 5, DEFAULT)


def test_saturate_norm_in_place() -> None:
    v = np.array([3.0, 4.0])
    assert saturate_norm(v, 1.0)
    np.testing.assert_allclose(v, [0.6, 0.8], rtol=1e-15)
    assert not saturate_norm(v, 2.0)
    for value in (1e200, 1.7e308):  # |v|² overflows; for 1.7e308 |v| itself overflows
        huge = np.array([value, -value])
        assert saturate_norm(huge, 1.0)
        np.testing.assert_allclose(huge, [math.sqrt(0.5), -math.sqrt(0.5)], rtol=1e-15)


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("force_gain_mm_per_n_s", -1.0, ">= 0.0"),
        ("torque_gain_deg_per_n_m_s", math.nan, "finite"),
        ("max_linear_speed", -0.1, ">= 0.0"),
        ("max_angular_speed", "fast", "number"),
        ("handle_rotation_rpy", [0.0, 0.0], "3 values"),
        ("handle_rotation_rpy", [0.0, 0.0, 7.0], "<= 6.28"),
    ],
)
def test_bad_parameters_raise_naming_the_parameter(name: str, value: object, message: str) -> None:
    with pytest.raises(ParameterError, match=rf"^{name}.*{message}"):
        from_mapping(TwistParams, {name: value})
    with pytest.raises(ParameterError, match=rf"^{name}"):
        TwistParams(**{name: value})  # type: ignore[arg-type]


def test_parameters_round_trip_and_describe_units() -> None:
    params = from_mapping(
        TwistParams, {"force_gain_mm_per_n_s": 2, "handle_rotation_rpy": [0, 1, 0]}
    )
    assert params.force_gain == pytest.approx(0.002)
    assert params.handle_rotation_rpy == (0.0, 1.0, 0.0)
    assert from_mapping(TwistParams, to_mapping(params)) == params
    units = {info.name: info.unit for info in describe(TwistParams)}
    assert units == {
        "force_gain_mm_per_n_s": "mm/(N·s)",
        "torque_gain_deg_per_n_m_s": "°/(N·m·s)",
        "max_linear_speed": "m/s",
        "max_angular_speed": "rad/s",
        "handle_rotation_rpy": "rad",
    }
    assert all(info.description and info.equation for info in describe(TwistParams))
    with pytest.raises(ParameterError, match="unknown parameter"):
        from_mapping(TwistParams, {"force_gain": 1.4})
