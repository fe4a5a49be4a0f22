"""Force profiles: YAML and CSV loading, interpolation, events, errors, shipped profiles."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from ltsc_ftsensor_sim.sensor.force_profile import ForceProfile, ForceProfileError, ProfileEvent

ROOT = Path(__file__).resolve().parents[2]
PROFILES = ROOT / "ltsc_ftsensor_sim" / "config" / "profiles"


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_linear_interpolation_and_holding_outside(tmp_path: Path) -> None:
    profile = ForceProfile.load(
        write(
            tmp_path,
            "p.yaml",
            yaml.safe_dump(
                {
                    "keyframes": [
                        {"t": 1.0, "force": [0, 0, 0]},
                        {"t": 3.0, "force": [10, -2, 0], "torque": [0, 0, 1]},
                        {"t": 4.0, "wrench": [0, 0, 5, 0, 0, 0]},
                    ]
                }
            ),
        )
    )
    np.testing.assert_array_equal(profile.wrench_at(0.0), np.zeros(6))  # first keyframe holds
    np.testing.assert_allclose(profile.wrench_at(2.0), [5, -1, 0, 0, 0, 0.5])
    np.testing.assert_allclose(profile.wrench_at(3.0), [10, -2, 0, 0, 0, 1])
    np.testing.assert_allclose(profile.wrench_at(3.5), [5, -1, 2.5, 0, 0, 0.5])
    np.testing.assert_allclose(profile.wrench_at(100.0), [0, 0, 5, 0, 0, 0])  # last holds
    assert profile.duration == 4.0
    assert profile.interpolation == "linear"


def test_step_interpolation_and_jumps() -> None:
    step = ForceProfile([0.0, 1.0, 2.0], [[1] * 6, [2] * 6, [3] * 6], interpolation="step")
    assert step.wrench_at(0.999)[0] == 1.0
    assert step.wrench_at(1.0)[0] == 2.0
    assert step.wrench_at(1.5)[0] == 2.0
    jump = ForceProfile([0.0, 1.0, 1.0, 2.0], [[0] * 6, [4] * 6, [8] * 6, [8] * 6])
    assert jump.wrench_at(0.5)[0] == pytest.approx(2.0)
    assert jump.wrench_at(1.0)[0] == 8.0  # the later keyframe applies from the jump on
    assert jump.wrench_at(1.5)[0] == 8.0


def test_events_fire_once_over_consecutive_windows() -> None:
    events = [
        ProfileEvent(0.0, "mode", "naive"),
        ProfileEvent(1.0, "button", "red"),
        ProfileEvent(1.0, "button", "green"),
        ProfileEvent(2.5, "mode", "learned"),
    ]
    profile = ForceProfile([0.0, 2.0], [[0] * 6, [0] * 6], events=list(reversed(events)))
    assert profile.duration == 2.5  # the last event is after the last keyframe
    seen = []
    ts = 0.001
    for k in range(3000):
        seen.extend(profile.events_between(k * ts, (k + 1) * ts))
    assert [(e.t, e.value) for e in seen] == [
        (0.0, "naive"),
        (1.0, "green"),  # same time: file order kept (sorted stably, here reversed input)
        (1.0, "red"),
        (2.5, "learned"),
    ]
    assert profile.events_between(1.0, 1.0) == ()
    assert len(profile.events_between(0.0, math.inf)) == 4


def test_csv_profile(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "p.csv",
        "# a comment\n"
        "t,fx,fy,fz,tx,ty,tz,button,mode\n"
        "0.0, 0, 0, 0, 0, 0, 0, ,\n"
        "1.0, 10, 0, 0, 0, 0, 0.2, red,\n"
        "\n"
        "2.0, 10, 0, 0, 0, 0, 0.2, , learned\n",
    )
    profile = ForceProfile.load(path)
    np.testing.assert_allclose(profile.wrench_at(0.5), [5, 0, 0, 0, 0, 0.1])
    assert [(e.t, e.kind, e.value) for e in profile.events] == [
        (1.0, "button", "red"),
        (2.0, "mode", "learned"),
    ]
    stepped = ForceProfile.load(path, interpolation="step")
    np.testing.assert_array_equal(stepped.wrench_at(0.5), np.zeros(6))
    minimal = ForceProfile.load(write(tmp_path, "m.csv", "t,fx,fy,fz,tx,ty,tz\n0,1,2,3,4,5,6\n"))
    np.testing.assert_array_equal(minimal.wrench_at(7.0), [1, 2, 3, 4, 5, 6])


BAD_YAML = {
    "not a mapping": ("- 1\n", "expected a mapping"),
    "broken yaml": ("keyframes: [{t: 0", "not valid YAML"),
    "no keyframes": ("description: x\n", "keyframes: expected a non-empty list"),
    "unknown field": ("keyframes: [{t: 0, force: [0, 0, 0]}]\nspeed: 3\n", "speed: unknown field"),
    "future version": ("version: 2\nkeyframes: [{t: 0, force: [0, 0, 0]}]\n", "newer"),
    "other format": (
        "format: ltsc-pose-library\nkeyframes: [{t: 0, force: [0, 0, 0]}]\n",
        "format: expected 'ltsc-force-profile'",
    ),
    "time goes back": (
        "keyframes: [{t: 1, force: [0, 0, 0]}, {t: 0.5, force: [0, 0, 0]}]\n",
        "keyframes[1]: time 0.5 s is before the previous 1.0 s",
    ),
    "negative time": ("keyframes: [{t: -1, force: [0, 0, 0]}]\n", "must be >= 0 s"),
    "missing time": ("keyframes: [{force: [0, 0, 0]}]\n", "keyframes[0].t: expected a number"),
    "short wrench": ("keyframes: [{t: 0, wrench: [0, 0, 0]}]\n", "keyframes[0].wrench"),
    "text force": ("keyframes: [{t: 0, force: [0, a, 0]}]\n", "keyframes[0].force[1]"),
    "nan force": ("keyframes: [{t: 0, force: [0, .nan, 0]}]\n", "must be finite"),
    "no wrench": ("keyframes: [{t: 0}]\n", "needs wrench"),
    "both wrench and force": (
        "keyframes: [{t: 0, wrench: [0, 0, 0, 0, 0, 0], force: [0, 0, 0]}]\n",
        "not both",
    ),
    "bad interpolation": (
        "interpolation: cubic\nkeyframes: [{t: 0, force: [0, 0, 0]}]\n",
        "interpolation: must be one of",
    ),
    "bad button": (
        "keyframes: [{t: 0, force: [0, 0, 0]}]\nevents: [{t: 1, button: blue}]\n",
        "events[0].button: must be one of ['red', 'green']",
    ),
    "bad mode": (
        "keyframes: [{t: 0, force: [0, 0, 0]}]\nevents: [{t: 1, mode: fast}]\n",
        "events[0].mode",
    ),
    "button and mode": (
        "keyframes: [{t: 0, force: [0, 0, 0]}]\nevents: [{t: 1, mode: naive, button: red}]\n",
        "exactly one of button or mode",
    ),
    "milliseconds": (
        "keyframes: [{t: 0, force: [0, 0, 0]}, {t: 100000, force: [0, 0, 0]}]\n",
        "day",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_YAML))
def test_bad_yaml_profiles(tmp_path: Path, case: str) -> None:
    text, message = BAD_YAML[case]
    path = write(tmp_path, "bad.yaml", text)
    with pytest.raises(ForceProfileError) as info:
        ForceProfile.load(path)
    assert message in str(info.value)
    assert str(path) in str(info.value)


BAD_CSV = {
    "empty": ("# nothing\n", "empty CSV profile"),
    "missing column": ("t,fx,fy,fz,tx,ty\n0,0,0,0,0,0\n", "missing column 'tz'"),
    "unknown column": ("t,fx,fy,fz,tx,ty,tz,speed\n0,0,0,0,0,0,0,1\n", "unknown column 'speed'"),
    "short row": ("t,fx,fy,fz,tx,ty,tz\n0,0,0,0,0,0\n", "row 2: expected 7 values"),
    "text cell": ("t,fx,fy,fz,tx,ty,tz\n0,0,x,0,0,0,0\n", "row 2.fy: not a number"),
    "no rows": ("t,fx,fy,fz,tx,ty,tz\n", "no rows"),
    "bad button": ("t,fx,fy,fz,tx,ty,tz,button\n0,0,0,0,0,0,0,blue\n", "events[0].button"),
    "infinite": ("t,fx,fy,fz,tx,ty,tz\n0,inf,0,0,0,0,0\n", "finite"),
}


@pytest.mark.parametrize("case", sorted(BAD_CSV))
def test_bad_csv_profiles(tmp_path: Path, case: str) -> None:
    text, message = BAD_CSV[case]
    with pytest.raises(ForceProfileError, match=message.replace("[", r"\[").replace(".", r"\.")):
        ForceProfile.load(write(tmp_path, "bad.csv", text))


def test_missing_file_and_unknown_type(tmp_path: Path) -> None:
    with pytest.raises(ForceProfileError, match="cannot read"):
        ForceProfile.load(tmp_path / "missing.yaml")
    with pytest.raises(ForceProfileError, match="unknown profile type"):
        ForceProfile.load(write(tmp_path, "p.json", "{}"))


def test_wrench_at_rejects_non_finite_time() -> None:
    with pytest.raises(ForceProfileError, match="finite"):
        ForceProfile([0.0], [[0] * 6]).wrench_at(float("nan"))


def test_shipped_push_x_profile() -> None:
    profile = ForceProfile.load(PROFILES / "push_x.yaml")
    for t in (0.0, 3.3, 10.0, 60.0):
        np.testing.assert_array_equal(profile.wrench_at(t), [10, 0, 0, 0, 0, 0])
    assert profile.events == ()


def test_shipped_paper_demo_profile_loads_in_order() -> None:
    profile = ForceProfile.load(PROFILES / "paper_demo.yaml")
    assert [(e.t, e.value) for e in profile.events] == [
        (17.0, "red"),
        (31.5, "green"),
        (32.0, "red"),
        (32.5, "learned"),
    ]
    assert profile.duration == 70.0
    assert np.linalg.norm(profile.wrench_at(10.0)[:3]) < 25.0  # below the 0.035 m/s saturation
