"""Step cost: one control cycle of each law, in-process, through the public core API.

``LearnedTaskSpaceController.step(wrench)`` for the naive, null-space and learned laws (the
learned one with 1 … 100 000 records: random configurations within the joint limits and
their forward kinematics as poses), the closest-record search alone (to show how it grows),
and, side by side, the same differential-IK step done with pin-pink: a QP with a frame task
for the tip (target = current tip pose moved by the commanded twist over Ts) and a posture
task toward the same recorded configuration, on the same URDF and state, with pink's
default configuration and velocity limits, solved by DAQP.

Every library has had ``RecordLibrary.build_index()`` called, as the controller's snapshot
has: from the crossover (``record_library._INDEX_MIN_RECORDS``) on, ``closest`` answers through
the k-d tree, below it by the linear scan. ``closest_<n>`` is that search;
``closest_linear_<n>`` the linear scan on the same records (a library without an index),
side by side; the build time of each index and a check that both give the same index on
50 poses are in the JSON (``index``).

All cases are measured in interleaved rounds (a batch of each case per round), so load on
the machine hits them alike. Each step is timed alone with ``perf_counter_ns``.

Targets (issue 6): learned ≤ 50 µs median with 100 records, ≤ 100 µs with 10 000.

Usage: ``bench/step_cost.py [--quick] [--profile]``.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import benchlib
import numpy as np
import numpy.typing as npt
from benchlib import Report, Target, print_table, print_targets, summary_us
from ltsc_control.core import record_library as library_module
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController, Mode
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.records import PoseRecord
from ltsc_control.core.robot_model import TIP_FRAME
from ltsc_control.core.twist import wrench_to_twist

FloatArray = npt.NDArray[np.float64]

#: Start configuration of every batch (rad): elbow bent, away from singularities and limits.
Q_START = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
#: Handle wrench of every step [f (N); τ (N·m)]: a moderate push, below the speed saturation.
WRENCH = np.array([4.0, -3.0, 2.0, 0.10, -0.05, 0.08])
RECORD_COUNTS_FULL = (1, 10, 100, 1_000, 10_000, 100_000)
RECORD_COUNTS_QUICK = (1, 100, 10_000)  # 10 000: above the crossover, so the tree runs too


def random_records(kinematics: RobotKinematics, count: int, seed: int) -> list[PoseRecord]:
    """``count`` records at random configurations within 95 % of the joint ranges."""
    rng = np.random.default_rng(seed)
    centre = 0.5 * (kinematics.q_min + kinematics.q_max)
    half = 0.5 * 0.95 * kinematics.q_range
    configurations = centre + half * rng.uniform(-1.0, 1.0, size=(count, kinematics.nq))
    records = []
    for i, q in enumerate(configurations):
        state = kinematics.compute(q)
        records.append(PoseRecord(state.tip_position, state.tip_rotation, q, stamp_ns=i))
    return records


@dataclass
class Case:
    """One measured thing: ``reset()`` untimed before each batch, ``step()`` timed."""

    name: str
    reset: Callable[[], None]
    step: Callable[[], object]
    samples: list[int]


def controller_case(
    name: str,
    kinematics: RobotKinematics,
    params: ControllerParams,
    mode: Mode,
    library: RecordLibrary | None,
) -> Case:
    controller = LearnedTaskSpaceController(kinematics, params, Q_START, mode=mode)
    controller.set_records(library)
    wrench = WRENCH.copy()

    def reset() -> None:
        controller.set_mode(mode)
        controller.set_configuration(Q_START)

    return Case(name, reset, lambda: controller.step(wrench), [])


def closest_case(name: str, kinematics: RobotKinematics, library: RecordLibrary) -> Case:
    state = kinematics.compute(Q_START)
    p, R = state.tip_position, state.tip_rotation
    return Case(name, lambda: None, lambda: library.closest(p, R), [])


def build_indexes(
    kinematics: RobotKinematics, libraries: dict[int, RecordLibrary]
) -> dict[str, Any]:
    """``build_index()`` on every library (median of 3 builds timed) and an agreement check."""
    rng = np.random.default_rng(7)
    queries = [kinematics.compute(Q_START + rng.normal(0.0, 0.3, 7)) for _ in range(50)]
    figures: dict[str, Any] = {"min_records": library_module._INDEX_MIN_RECORDS, "sizes": {}}
    for n, library in libraries.items():
        builds = []
        for _ in range(3):
            fresh = RecordLibrary.from_records(library.records)  # no index yet
            t0 = time.perf_counter()
            fresh.build_index()
            builds.append(1e3 * (time.perf_counter() - t0))
        library.build_index()
        linear = RecordLibrary.from_records(library.records)
        same = all(
            library.closest(s.tip_position, s.tip_rotation)
            == linear.closest(s.tip_position, s.tip_rotation)
            for s in queries
        )
        figures["sizes"][str(n)] = {
            "indexed": library.indexed,
            "build_ms": float(np.median(builds)) if library.indexed else 0.0,
            "same_index_as_linear_50_poses": same,
        }
    return figures


class PinkStep:
    """The same differential-IK step with pin-pink (frame task + posture task, QP)."""

    def __init__(
        self, kinematics: RobotKinematics, params: ControllerParams, record_q: FloatArray
    ) -> None:
        import pink
        import pinocchio as pin
        import qpsolvers
        from pink.tasks import FrameTask, PostureTask

        self._pin = pin
        self._pink = pink
        self.model = pin.buildModelFromXML(kinematics.urdf)  # same URDF as the core
        self.data = self.model.createData()
        self.solver = "daqp" if "daqp" in qpsolvers.available_solvers else None
        if self.solver is None:
            raise RuntimeError(
                f"pink needs a QP solver; qpsolvers sees {qpsolvers.available_solvers}"
            )
        self.configuration = pink.Configuration(self.model, self.data, Q_START.copy())
        self.frame_task = FrameTask(TIP_FRAME, position_cost=1.0, orientation_cost=1.0)
        self.posture_task = PostureTask(cost=1e-3)  # weak: acts (mostly) in the null space
        self.posture_task.set_target(np.asarray(record_q, dtype=np.float64))
        self.tasks = [self.frame_task, self.posture_task]
        self.params = params
        self.dt = params.cycle_time
        self.wrench = WRENCH.copy()
        self.q = Q_START.copy()

    def reset(self) -> None:
        self.q = Q_START.copy()

    def step(self) -> FloatArray:
        pin, dt = self._pin, self.dt
        configuration = self.configuration
        configuration.update(self.q)  # FK + Jacobians
        twist = wrench_to_twist(self.wrench, self.params)
        current = configuration.get_transform_frame_to_world(TIP_FRAME)
        target = pin.SE3(
            pin.exp3(twist[3:] * dt) @ current.rotation, current.translation + twist[:3] * dt
        )
        self.frame_task.set_target(target)
        velocity = self._pink.solve_ik(configuration, self.tasks, dt, solver=self.solver)
        self.q = configuration.integrate(velocity, dt)
        return self.q


def run_rounds(cases: list[Case], *, rounds: int, batch: int, warmup: int) -> None:
    """Interleaved: each round runs a batch of every case; samples accumulate per case."""
    perf = time.perf_counter_ns
    for case in cases:  # warm caches, lazy imports, allocator
        case.reset()
        for _ in range(warmup):
            case.step()
    for _ in range(rounds):
        for case in cases:
            case.reset()
            gc.collect()
            step, samples = case.step, case.samples
            for _ in range(batch):
                start = perf()
                step()
                samples.append(perf() - start)


def profile_learned(
    kinematics: RobotKinematics, params: ControllerParams, library: RecordLibrary, steps: int
) -> str:
    """pyinstrument text profile of ``steps`` learned steps (as one batch, reset every 500)."""
    from pyinstrument import Profiler

    case = controller_case("learned", kinematics, params, Mode.LEARNED, library)
    profiler = Profiler(interval=0.0001)
    profiler.start()
    for i in range(steps):
        if i % 500 == 0:
            case.reset()
        case.step()
    profiler.stop()
    text: str = profiler.output_text(unicode=True, color=False, show_all=False)
    return text


def _is_step(name: str) -> bool:
    """A whole control step (compared with pink), not one of its parts."""
    return name in ("naive", "null_space", "pink_daqp") or name.startswith("learned_")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run (a few seconds)")
    parser.add_argument(
        "--profile", action="store_true", help="also print a pyinstrument profile (100 records)"
    )
    parser.add_argument("--results-dir", help="where to write step_cost.json")
    args = parser.parse_args(argv)

    counts = RECORD_COUNTS_QUICK if args.quick else RECORD_COUNTS_FULL
    rounds, batch, warmup = (4, 100, 50) if args.quick else (20, 500, 200)

    params = ControllerParams()
    kinematics = RobotKinematics.from_variant(
        params.robot_variant, endoscope_length=params.endoscope_length
    )
    t0 = time.perf_counter()
    all_records = random_records(kinematics, max(counts), seed=6)
    print(
        f"{len(all_records)} random records (FK of random configurations) in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    libraries = {n: RecordLibrary.from_records(all_records[:n]) for n in counts}
    index_figures = build_indexes(kinematics, libraries)  # as the controller's snapshot has it
    linear_libraries = {n: RecordLibrary.from_records(all_records[:n]) for n in counts}
    for n, entry in index_figures["sizes"].items():
        built = f"k-d tree built in {entry['build_ms']:.1f} ms" if entry["indexed"] else "no index"
        same = entry["same_index_as_linear_50_poses"]
        print(f"{n} records: {built}, same index as the linear scan on 50 poses: {same}")

    # The record the learned law uses from Q_START with 100 records (or the largest quick
    # count below it): pink's posture task aims at the same configuration.
    reference_n = 100 if 100 in libraries else max(counts)
    start_state = kinematics.compute(Q_START)
    reference_index = libraries[reference_n].closest(
        start_state.tip_position, start_state.tip_rotation
    )
    assert reference_index is not None
    record_q = libraries[reference_n][reference_index].q

    cases = [
        controller_case("naive", kinematics, params, Mode.NAIVE, None),
        controller_case("null_space", kinematics, params, Mode.NULL_SPACE, None),
    ]
    cases += [
        controller_case(f"learned_{n}", kinematics, params, Mode.LEARNED, libraries[n])
        for n in counts
    ]
    for n in counts:
        cases.append(closest_case(f"closest_{n}", kinematics, libraries[n]))
        cases.append(closest_case(f"closest_linear_{n}", kinematics, linear_libraries[n]))
    pink_step = PinkStep(kinematics, params, record_q)
    cases.append(Case("pink_daqp", pink_step.reset, pink_step.step, []))

    print(f"{len(cases)} cases × {rounds} rounds × {batch} steps, interleaved")
    run_rounds(cases, rounds=rounds, batch=batch, warmup=warmup)

    stats = {case.name: summary_us(case.samples) for case in cases}
    pink_median = stats["pink_daqp"]["median"]
    rows = []
    for case in cases:
        s = stats[case.name]
        ratio = s["median"] / pink_median if _is_step(case.name) else ""
        rows.append([case.name, s["median"], s["p90"], s["p99"], s["max"], ratio])
    print_table(rows, ["case", "median µs", "p90 µs", "p99 µs", "max µs", "median / pink"])

    growth = {
        str(n): {
            "learned_median_us": stats[f"learned_{n}"]["median"],
            "closest_median_us": stats[f"closest_{n}"]["median"],
            "closest_linear_median_us": stats[f"closest_linear_{n}"]["median"],
            "indexed": index_figures["sizes"][str(n)]["indexed"],
        }
        for n in counts
    }
    print(
        "growth with records (median µs): "
        + ", ".join(
            f"{n}: {g['learned_median_us']:.1f} (search {g['closest_median_us']:.1f}"
            + (f" tree, linear {g['closest_linear_median_us']:.1f}" if g["indexed"] else "")
            + ")"
            for n, g in growth.items()
        )
    )
    for n in counts:
        print(f"pink / learned_{n} median: {pink_median / stats[f'learned_{n}']['median']:.2f}×")

    report = Report("step_cost", args.quick)
    report.figures = {
        "unit": "µs",
        "rounds": rounds,
        "batch": batch,
        "record_counts": list(counts),
        "cases": stats,
        "growth": growth,
        "pink": {
            "solver": pink_step.solver,
            "tasks": "FrameTask(endoscope_tip, cost 1/1) + PostureTask(cost 1e-3, record q)",
            "limits": "pink defaults: configuration + velocity limits",
            "posture_target_record": {"library_size": reference_n, "index": reference_index},
            "median_us": pink_median,
        },
        "index": index_figures,
        "ratio_to_pink": {
            case.name: stats[case.name]["median"] / pink_median
            for case in cases
            if _is_step(case.name)
        },
    }
    if 100 in counts:
        report.targets.append(
            Target("learned step median, 100 records", stats["learned_100"]["median"], 50.0, "µs")
        )
    if 10_000 in counts:
        report.targets.append(
            Target(
                "learned step median, 10 000 records", stats["learned_10000"]["median"], 100.0, "µs"
            )
        )
    report.notes.append(
        "wall time per step incl. the next state's FK/Jacobians; the machine is shared, "
        "cases interleaved in rounds"
    )
    print_targets(report.targets)
    if args.profile:
        text = profile_learned(kinematics, params, libraries[reference_n], 20_000)
        print(text)
        report.figures["profile_learned_text"] = text
    report.write(benchlib.results_dir_from(args.results_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
