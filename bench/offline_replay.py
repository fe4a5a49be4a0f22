"""Offline replay: a 10-minute session through the control core, without middleware.

The session (generated first, not timed) is what the sensor node would have published on
``handle/wrench_raw`` at 1 kHz during ten minutes of the paper's study task, done again
and again: the scripted operator of ``ltsc_ftsensor_sim/config/profiles/paper_demo.yaml``
(naive push to the target, red → null space, reshape, green → record, red, learned mode,
away and back; 70 s), each repetition starting from the scenario's initial configuration
(``ltsc_control/scenarios/paper.yaml``), the applied wrench passed through the seeded
Mini45 model (noise, drift, resolution). Records accumulate over the session (Eq. 1
overwrites them), so the learned law has them from the first green press on.

The recorded session is what a ``ros2 bag record`` of the study would hold for the
controller: the ``handle/wrench`` stream (the sensor node's 100 ms moving median of the raw
stream, computed here untimed) and the button and mode events. The replay, timed: per 1 ms
sample, ``LearnedTaskSpaceController.step`` on the recorded wrench, with the events applied
between steps as the node would; × real time = session length / wall time. The target is
on this replay (the control core). A second timed replay starts from ``handle/wrench_raw``
and runs ``MovingMedianFilter.push`` (the sensor package) before each step, for whoever
replays raw sensor data. A shorter instrumented slice then splits the cost: filter, step
(per mode).

Target (issue 6): ≥ 50× real time.

Usage: ``bench/offline_replay.py [--quick] [--minutes M] [--profile]``.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass

import benchlib
import numpy as np
import numpy.typing as npt
from benchlib import Report, Target, print_table, print_targets, summary_us
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController, Mode
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.scenario import (
    DEFAULT_SCENARIO_FILE,
    Scenario,
    load_scenario,
    target_reached,
)
from ltsc_control.resources import resolve_scenario_file, resource_path
from ltsc_ftsensor_sim.sensor.force_profile import ForceProfile
from ltsc_ftsensor_sim.sensor.median_filter import MovingMedianFilter
from ltsc_ftsensor_sim.sensor.mini45 import Mini45Model, Mini45Params

FloatArray = npt.NDArray[np.float64]
RATE_HZ = 1000.0


@dataclass
class Session:
    """Raw and filtered wrench samples (n, 6) at 1 kHz and the actions between samples."""

    raw: FloatArray  # handle/wrench_raw
    filtered: FloatArray  # handle/wrench: the moving median of raw (reset at each "start")
    actions: dict[int, list[str]]  # sample index → "start", "red", "green", "mode:<name>"
    repetition_s: float

    @property
    def seconds(self) -> float:
        return self.raw.shape[0] / RATE_HZ


def make_session(profile: ForceProfile, seconds: float, seed: int) -> Session:
    """The profile repeated to fill ``seconds``, through the Mini45 model."""
    n = round(seconds * RATE_HZ)
    sensor = Mini45Model(Mini45Params(), seed=seed)
    repetition = profile.duration
    per_rep = round(repetition * RATE_HZ)
    raw = np.empty((n, 6))
    actions: dict[int, list[str]] = defaultdict(list)
    applied_one = np.array([profile.wrench_at(k / RATE_HZ) for k in range(per_rep)])
    for start in range(0, n, per_rep):
        actions[start].append("start")
        for event in profile.events:
            index = start + round(event.t * RATE_HZ)
            if index < n:
                actions[index].append(
                    event.value if event.kind == "button" else f"mode:{event.value}"
                )
    for k in range(n):
        raw[k], _ = sensor.measure(applied_one[k % per_rep], k / RATE_HZ)
    filtered = np.empty_like(raw)
    median = MovingMedianFilter.for_rate(RATE_HZ)
    for k in range(n):
        if "start" in actions.get(k, ()):
            median.reset()
        filtered[k] = median.push(raw[k])
    return Session(raw, filtered, dict(actions), repetition)


class Replayer:
    """Filter + controller + the node's handling of buttons and modes, no middleware."""

    def __init__(self, scenario: Scenario, params: ControllerParams) -> None:
        self.params = params
        self.kinematics = RobotKinematics.from_variant(
            scenario.robot_variant, endoscope_length=scenario.endoscope_length
        )
        self.scenario = scenario
        self.controller = LearnedTaskSpaceController(
            self.kinematics, params, scenario.initial_configuration, mode=Mode.NAIVE
        )
        self.filter = MovingMedianFilter.for_rate(RATE_HZ)
        self.library = RecordLibrary()
        self.reached_at_end_of_repetition: list[bool] = []

    def act(self, action: str, k: int) -> None:
        c = self.controller
        if action == "start":
            if k > 0:
                state = c.state
                self.reached_at_end_of_repetition.append(
                    target_reached(state.tip_position, state.tip_rotation, self.scenario)
                )
            c.set_mode(Mode.NAIVE)
            c.set_configuration(self.scenario.initial_configuration)
            self.filter.reset()
        elif action == "red":
            c.toggle_space()
        elif action == "green":
            self.library.add(c.make_record(stamp_ns=k * 1_000_000))
            c.set_records(self.library)
        elif action.startswith("mode:"):
            c.set_mode(Mode[action.removeprefix("mode:").upper()])

    def run(
        self, session: Session, start: int = 0, stop: int | None = None, *, raw: bool = False
    ) -> tuple[float, float]:
        """Replay samples [start, stop) of the recorded handle/wrench, or with ``raw`` of
        handle/wrench_raw through the filter; returns wall and thread CPU time (s)."""
        actions = session.actions
        push, step, act = self.filter.push, self.controller.step, self.act
        samples = session.raw if raw else session.filtered
        end = samples.shape[0] if stop is None else stop
        t0, c0 = time.perf_counter(), time.thread_time()
        if raw:
            for k in range(start, end):
                todo = actions.get(k)
                if todo is not None:
                    for action in todo:
                        act(action, k)
                step(push(samples[k]))
        else:
            for k in range(start, end):
                todo = actions.get(k)
                if todo is not None:
                    for action in todo:
                        act(action, k)
                step(samples[k])
        return time.perf_counter() - t0, time.thread_time() - c0

    def run_instrumented(
        self, session: Session, start: int, stop: int
    ) -> dict[str, dict[str, float]]:
        """Same loop with each call timed: filter, step per mode."""
        perf = time.perf_counter_ns
        raw, actions = session.raw, session.actions
        filter_ns: list[int] = []
        step_ns: dict[str, list[int]] = defaultdict(list)
        for k in range(start, stop):
            todo = actions.get(k)
            if todo is not None:
                for action in todo:
                    self.act(action, k)
            t0 = perf()
            filtered = self.filter.push(raw[k])
            t1 = perf()
            mode = self.controller.mode
            self.controller.step(filtered)
            t2 = perf()
            filter_ns.append(t1 - t0)
            step_ns[mode.name.lower()].append(t2 - t1)
        out = {"filter_push": summary_us(filter_ns)}
        out.update({f"step_{mode}": summary_us(v) for mode, v in sorted(step_ns.items())})
        return out


def minimal_naive_floor(
    session: Session, scenario: Scenario, params: ControllerParams, stop: int
) -> tuple[float, float]:
    """CPU time (s) of the same samples through the least a Python naive law can do:
    filter + FK/Jacobian (pinocchio) + J⁺ẋ by one Cholesky solve (LAPACK dposv) + Euler
    step; no limits, no checks, no result object. Returns (filter + step, step only) CPU s.

    Not a replacement for the core: a floor showing what the interpreter costs per sample.
    """
    import pinocchio as pin
    from scipy.linalg import lapack

    kinematics = RobotKinematics.from_variant(
        scenario.robot_variant, endoscope_length=scenario.endoscope_length
    )
    model = pin.buildModelFromXML(kinematics.urdf)
    data = model.createData()
    tip = model.getFrameId(kinematics.tip_frame)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    gain = params.wrench_to_twist_matrix  # [c_p R, 0; 0, c_o R], no saturation
    damping = params.damping**2 * np.eye(6)
    ts = params.cycle_time
    raw = session.raw

    def run(with_filter: bool) -> float:
        q = np.array(scenario.initial_configuration, dtype=np.float64)
        push = MovingMedianFilter.for_rate(RATE_HZ).push
        c0 = time.thread_time()
        for k in range(stop):
            wrench = push(raw[k]) if with_filter else raw[k]
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacement(model, data, tip)
            J = pin.getFrameJacobian(model, data, tip, lwa)
            _, x, _ = lapack.dposv(J @ J.T + damping, gain @ wrench)  # (J Jᵀ + λ²I) x = ẋ
            q = q + ts * (J.T @ x)
        return time.thread_time() - c0

    return run(True), run(False)


def pyinstrument_text(function: Callable[[], object]) -> str:
    from pyinstrument import Profiler

    profiler = Profiler(interval=0.0002)
    profiler.start()
    function()
    profiler.stop()
    text: str = profiler.output_text(unicode=True, color=False)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 20 s session")
    parser.add_argument("--minutes", type=float, help="session length (default 10)")
    parser.add_argument("--profile", action="store_true", help="also print a pyinstrument profile")
    parser.add_argument("--results-dir", help="where to write offline_replay.json")
    args = parser.parse_args(argv)
    seconds = 60.0 * args.minutes if args.minutes else (20.0 if args.quick else 600.0)

    profile_path = resource_path("ltsc_ftsensor_sim", "config/profiles/paper_demo.yaml")
    scenario_path = resolve_scenario_file(DEFAULT_SCENARIO_FILE)
    assert scenario_path is not None
    profile = ForceProfile.load(profile_path)
    scenario = load_scenario(scenario_path)
    params = ControllerParams(
        robot_variant=scenario.robot_variant, endoscope_length=scenario.endoscope_length
    )

    t0 = time.perf_counter()
    session = make_session(profile, seconds, seed=6)
    generation_s = time.perf_counter() - t0
    print(
        f"session: {session.seconds:g} s = {session.raw.shape[0]} samples at 1 kHz "
        f"({session.seconds / session.repetition_s:.2f} × the {session.repetition_s:g} s "
        f"operator script), generated in {generation_s:.1f} s (not timed)"
    )

    load_before = benchlib.machine_info()["load_average_1_5_15"]
    replayer = Replayer(scenario, params)
    gc.collect()
    wall, cpu = replayer.run(session)
    speed, speed_cpu = session.seconds / wall, session.seconds / cpu
    per_sample_us = wall / session.raw.shape[0] * 1e6
    print(
        f"replay of handle/wrench: {wall:.2f} s wall for {session.seconds:g} s → "
        f"{speed:.1f}× real time ({per_sample_us:.1f} µs per 1 ms sample: step + loop)"
    )
    print(
        f"        {cpu:.2f} s CPU of the replay thread → {speed_cpu:.1f}× real time on CPU "
        f"time (wall/CPU = {wall / cpu:.2f}; load average before: {load_before})"
    )
    records = len(replayer.library)
    reached = replayer.reached_at_end_of_repetition
    raw_replayer = Replayer(scenario, params)
    gc.collect()
    raw_wall, raw_cpu = raw_replayer.run(session, raw=True)
    raw_speed = session.seconds / raw_wall
    print(
        f"replay of handle/wrench_raw through the filter: {raw_wall:.2f} s wall → "
        f"{raw_speed:.1f}× real time ({raw_wall / session.raw.shape[0] * 1e6:.1f} µs per "
        f"sample: filter + step + loop; {session.seconds / raw_cpu:.1f}× on CPU time)"
    )

    # Instrumented slice: the first repetition (all three modes), fresh state.
    slice_stop = min(session.raw.shape[0], round(session.repetition_s * RATE_HZ))
    split = Replayer(scenario, params).run_instrumented(session, 0, slice_stop)
    rows = [[name, s["n"], s["median"], s["mean"], s["p99"], s["max"]] for name, s in split.items()]
    print("cost split over one repetition (µs per sample):")
    print_table(rows, ["part", "samples", "median", "mean", "p99", "max"])
    mean_filter = split["filter_push"]["mean"]
    step_total = sum(s["mean"] * s["n"] for k, s in split.items() if k.startswith("step_"))
    step_count = sum(s["n"] for k, s in split.items() if k.startswith("step_"))
    mean_step = step_total / step_count
    print(
        f"mean step {mean_step:.1f} µs (+ mean filter {mean_filter:.1f} µs from the raw "
        "stream); 50× real time needs ≤ 20 µs per sample"
    )

    floor_both, floor_step = minimal_naive_floor(session, scenario, params, slice_stop)
    floor_both_us = floor_both / slice_stop * 1e6
    floor_step_us = floor_step / slice_stop * 1e6
    print(
        f"floor (same slice, CPU time): minimal naive law {floor_step_us:.1f} µs, with the "
        f"filter {floor_both_us:.1f} µs per sample → at most {1e3 / floor_both_us:.0f}× "
        "real time for filter + the barest Python step"
    )

    report = Report("offline_replay", args.quick)
    report.figures = {
        "session_seconds": session.seconds,
        "samples": int(session.raw.shape[0]),
        "full_session_replayed": True,
        "generation_seconds_untimed": generation_s,
        "replay_wall_seconds": wall,
        "replay_cpu_seconds": cpu,
        "times_real_time": speed,
        "times_real_time_cpu": speed_cpu,
        "raw_through_filter_wall_seconds": raw_wall,
        "raw_through_filter_cpu_seconds": raw_cpu,
        "raw_through_filter_times_real_time": raw_speed,
        "load_average_before": load_before,
        "us_per_sample": per_sample_us,
        "records_at_end": records,
        "target_reached_at_end_of_repetitions": reached,
        "split_first_repetition_us": split,
        "mean_filter_us": mean_filter,
        "mean_step_us": mean_step,
        "floor_minimal_naive_step_cpu_us": floor_step_us,
        "floor_filter_plus_minimal_step_cpu_us": floor_both_us,
        "source": "paper_demo.yaml operator profile repeated, through Mini45Model (seed 6)",
    }
    report.targets = [
        Target(
            "offline replay speed, recorded handle/wrench (wall time)",
            speed,
            50.0,
            "× real time",
            op=">=",
            note=f"{per_sample_us:.1f} µs per sample; {speed_cpu:.1f}× on the replay "
            f"thread's CPU time; from the raw stream through the filter {raw_speed:.1f}×",
        )
    ]
    print_targets(report.targets)
    if args.profile:
        slice_replayer = Replayer(scenario, params)
        text = pyinstrument_text(lambda: slice_replayer.run(session, 0, slice_stop))
        print(text)
        report.figures["profile_text"] = text
    report.write(benchlib.results_dir_from(args.results_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
