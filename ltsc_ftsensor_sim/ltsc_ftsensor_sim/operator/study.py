"""The in-silico user study: the paper's protocol, run by simulated participants offline.

Per participant (method.md, "User study"): task **P** (naive task space control to the
cone, null space until the arm is collision-free, record), then **N** (naive; the records
ignored) and **L** (learned; P's records), in the crossover order of the participant's group
(1: P-N-L, 2: P-L-N; a balanced random assignment drawn from the study seed). Every task
starts from the scenario's initial configuration; the red button (null space) is available
in every task; each task is done once. Durations are those of the task tracker
(``ltsc_control.core.task``): from the task's start to the first moment of the goal (tip in
the cone and arm collision-free) held for its settle time. A task not completed within the
time limit is recorded with ``completed = no`` and the limit as its duration.

Seeds: the study seed S gives a ``SeedSequence``; its child 0 assigns the groups, child i
(1…n) is participant i's, split into the person's parameters (a draw from the population),
their tremor/noise/lapses and the sensor's noise. Participant i is the same person in a
study of any size, and a participant's result depends only on its seed, so ``jobs``
processes give the same results, and the same CSV bytes, as one.

The NASA-TLX columns of the CSV are left empty: simulated participants fill in no
questionnaire, and ratings are not invented.
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ltsc_control.core import params as _params
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, Mode
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.scenario import Scenario, load_scenario
from ltsc_control.study.data import BASE_COLUMNS, COMPLETED_COLUMN, GROUP_ORDERS, RATING_COLUMNS

from ltsc_ftsensor_sim.operator.closed_loop import ClosedLoopParams, OfflineSession, TaskOutcome
from ltsc_ftsensor_sim.operator.model import SimulatedOperator, TaskBrief
from ltsc_ftsensor_sim.operator.params import DEFAULT_POPULATION, OperatorParams, OperatorPopulation

TASK_MODES: dict[str, Mode] = {"P": Mode.NAIVE, "N": Mode.NAIVE, "L": Mode.LEARNED}
CSV_COLUMNS: tuple[str, ...] = (*BASE_COLUMNS, *RATING_COLUMNS, COMPLETED_COLUMN)


@dataclass(frozen=True)
class StudyConfig:
    """What is simulated: the scenario, the controller's learned gradient, the loop, the
    population; ``controller_overrides``: further ``ControllerParams`` values (for sweeps,
    e.g. ``{"null_space_gain": 0.1}``), validated by name."""

    scenario_file: str
    learned_gradient: str = "normalised"
    loop: ClosedLoopParams = field(default_factory=ClosedLoopParams)
    population: OperatorPopulation = DEFAULT_POPULATION
    controller_overrides: Mapping[str, Any] = field(default_factory=dict)

    def controller_params(self, scenario: Scenario) -> ControllerParams:
        """The controller's parameters for ``scenario`` (its robot) and this study."""
        values = {
            "robot_variant": scenario.robot_variant,
            "endoscope_length": scenario.endoscope_length,
            "learned_gradient": self.learned_gradient,
        }
        values.update(self.controller_overrides)
        return ControllerParams.from_mapping(values)


@dataclass(frozen=True, eq=False)
class ParticipantResult:
    """One simulated participant: who they are and how each task went (in task order)."""

    participant: str
    index: int
    group: int
    params: OperatorParams
    outcomes: tuple[TaskOutcome, ...]

    def outcome(self, label: str) -> TaskOutcome:
        """The outcome of task ``label`` (P, N or L)."""
        for outcome in self.outcomes:
            if outcome.label == label:
                return outcome
        raise KeyError(label)

    def duration(self, label: str) -> float:
        """Task duration for the CSV: the tracker's, or the elapsed time if not completed."""
        outcome = self.outcome(label)
        return outcome.duration_s if outcome.duration_s is not None else outcome.elapsed_s


def participant_id(index: int) -> str:
    """``s01``, ``s02``, … (1-based index)."""
    return f"s{index:02d}"


def assign_groups(participants: int, seed: int) -> list[int]:
    """Balanced random crossover groups: half 1 (P-N-L), half 2 (P-L-N), the odd one drawn."""
    if participants < 1:
        raise ParameterError(f"participants: must be >= 1, got {participants}")
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    groups = [1, 2] * (participants // 2)
    if participants % 2:
        groups.append(int(rng.integers(1, 3)))
    return [int(g) for g in rng.permutation(groups)]


def _participant_seeds(seed: int, index: int) -> list[np.random.SeedSequence]:
    """Participant ``index``'s (1-based) seeds: person, behaviour, sensor."""
    root = np.random.SeedSequence(seed, spawn_key=(index,))
    return list(root.spawn(3))


_WORKER_CACHE: dict[tuple[str, str], tuple[Scenario, RobotKinematics, RobotKinematics]] = {}


def _models(config: StudyConfig) -> tuple[Scenario, RobotKinematics, RobotKinematics]:
    key = (config.scenario_file, config.learned_gradient)
    cached = _WORKER_CACHE.get(key)
    if cached is None:
        scenario = load_scenario(config.scenario_file)
        build = RobotKinematics.from_variant
        controller_kinematics = build(
            scenario.robot_variant, endoscope_length=scenario.endoscope_length
        )
        person_kinematics = build(
            scenario.robot_variant, endoscope_length=scenario.endoscope_length
        )
        cached = (scenario, controller_kinematics, person_kinematics)
        _WORKER_CACHE[key] = cached
    return cached


def simulate_participant(
    config: StudyConfig, seed: int, index: int, group: int
) -> ParticipantResult:
    """Participant ``index`` (1-based) of the study with seed ``seed``, in ``group``."""
    scenario, controller_kinematics, person_kinematics = _models(config)
    person_seed, behaviour_seed, sensor_seed = _participant_seeds(seed, index)
    params = config.population.draw(person_seed)
    operator = SimulatedOperator(
        params,
        kinematics=person_kinematics,
        collision=ArmCollisionModel.from_kinematics(person_kinematics),
        seed=behaviour_seed,
    )
    controller_params = config.controller_params(scenario)
    session = OfflineSession(
        scenario,
        operator,
        controller_params=controller_params,
        sensor_seed=int(sensor_seed.generate_state(1)[0]),
        loop_params=config.loop,
        kinematics=controller_kinematics,
    )
    outcomes = []
    for label in GROUP_ORDERS[group].split("-"):
        brief = TaskBrief(label=label, scenario=scenario, record=label == "P")
        outcomes.append(session.run_task(brief, TASK_MODES[label]))
    return ParticipantResult(
        participant=participant_id(index),
        index=index,
        group=group,
        params=params,
        outcomes=tuple(outcomes),
    )


def _simulate_one(job: tuple[StudyConfig, int, int, int]) -> ParticipantResult:
    return simulate_participant(*job)


def simulate_study(
    config: StudyConfig, *, participants: int, seed: int, jobs: int = 1
) -> list[ParticipantResult]:
    """Every participant, in order; ``jobs`` > 1 runs them in that many processes."""
    if jobs < 1:
        raise ParameterError(f"jobs: must be >= 1, got {jobs}")
    groups = assign_groups(participants, seed)
    work = [(config, seed, i + 1, groups[i]) for i in range(participants)]
    if jobs == 1 or participants == 1:
        return [_simulate_one(job) for job in work]
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, participants), mp_context=context) as pool:
        return list(pool.map(_simulate_one, work))


def study_csv(results: Sequence[ParticipantResult]) -> str:
    """The study CSV (docs/study.md): one row per participant and task, in task order;
    the NASA-TLX cells empty; ``completed`` yes/no."""
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    stream.write(
        "# ltsc in-silico study (ltsc study simulate): simulated participants, not people.\n"
        "# duration_s from the task tracker; tlx_* empty (no questionnaire is simulated);\n"
        "# completed = no: stopped at the time limit, duration_s is that limit.\n"
    )
    writer.writerow(CSV_COLUMNS)
    for result in results:
        for outcome in result.outcomes:
            writer.writerow(
                [
                    result.participant,
                    result.group,
                    outcome.label,
                    f"{result.duration(outcome.label):.3f}",
                    *([""] * len(RATING_COLUMNS)),
                    "yes" if outcome.completed else "no",
                ]
            )
    return stream.getvalue()


def _seconds(value: float, completed: bool) -> str:
    return f"{value:7.2f}" + (" " if completed else "*")


def format_table(results: Sequence[ParticipantResult]) -> str:
    """The per-participant table of durations (s) printed by ``ltsc study simulate``."""
    lines = [
        "participant  group  order   P (s)    N (s)    L (s)    N-L (s)  faster  null space N/L (s)"
    ]
    faster = 0
    for r in results:
        p, n, l_ = (r.outcome(x) for x in ("P", "N", "L"))
        difference = r.duration("N") - r.duration("L")
        faster += difference > 0
        lines.append(
            f"{r.participant:<11}  {r.group:^5}  {GROUP_ORDERS[r.group]}  "
            f"{_seconds(r.duration('P'), p.completed)} {_seconds(r.duration('N'), n.completed)} "
            f"{_seconds(r.duration('L'), l_.completed)} {difference:8.2f}  "
            f"{'L' if difference > 0 else 'N':^6}  {n.null_space_s:5.1f} / {l_.null_space_s:4.1f}"
        )
    durations = {x: [r.duration(x) for r in results] for x in ("P", "N", "L")}
    medians = "  ".join(f"{x} {np.median(v):.2f} s" for x, v in durations.items())
    lines.append(f"median: {medians}; learned faster for {faster} of {len(results)}")
    if any(not o.completed for r in results for o in r.outcomes):
        lines.append("* not completed within the time limit (the limit is shown)")
    return "\n".join(lines) + "\n"


def participants_json(
    results: Sequence[ParticipantResult], *, config: StudyConfig, seed: int
) -> dict[str, Any]:
    """Everything about the run, for analysis: the config, each person's parameters and
    each task's figures."""

    def task(outcome: TaskOutcome) -> dict[str, Any]:
        return {
            "task": outcome.label,
            "mode": outcome.mode.name,
            "completed": outcome.completed,
            "duration_s": outcome.duration_s,
            "duration_from_input_s": outcome.duration_from_input_s,
            "first_input_s": outcome.first_input_s,
            "first_reached_s": outcome.first_reached_s,
            "completed_s": outcome.completed_s,
            "elapsed_s": outcome.elapsed_s,
            "red_presses": outcome.red_presses,
            "green_presses": outcome.green_presses,
            "presses": [
                {
                    "time_s": press.time_s,
                    "button": press.button,
                    "target_reached": press.target_reached,
                    "collision_free": press.collision_free,
                    "clearance_m": press.clearance,
                }
                for press in outcome.presses
            ],
            "null_space_s": outcome.null_space_s,
            "final_clearance_m": outcome.final_clearance,
            "final_position_error_m": outcome.final_position_error,
            "final_angle_error_deg": math.degrees(outcome.final_angle_error),
        }

    return {
        "format": "ltsc-in-silico-study",
        "version": 1,
        "seed": seed,
        "scenario_file": config.scenario_file,
        "learned_gradient": config.learned_gradient,
        "controller_overrides": dict(config.controller_overrides),
        "loop": _params.to_mapping(config.loop),
        "participants": [
            {
                "participant": r.participant,
                "index": r.index,
                "group": r.group,
                "order": GROUP_ORDERS[r.group],
                "params": _params.to_mapping(r.params),
                "tasks": [task(o) for o in r.outcomes],
            }
            for r in results
        ],
    }


def write_results(
    results: Sequence[ParticipantResult], out_dir: Path, *, config: StudyConfig, seed: int
) -> tuple[Path, Path]:
    """``study.csv`` and ``participants.json`` in ``out_dir`` (created); their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / "study.csv"
    json_path = out_dir / "participants.json"
    _atomic_write(csv_path, study_csv(results))
    text = json.dumps(participants_json(results, config=config, seed=seed), indent=2)
    _atomic_write(json_path, text + "\n")
    return csv_path, json_path


def _atomic_write(path: Path, text: str) -> None:
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(text, encoding="utf-8")
    os.replace(temporary, path)
