"""The scripted operator of config/profiles/paper_demo.yaml against the paper scenario.

Replays the profile through the sensor model (noise and drift off, resolution on), the
100 ms median filter and the controller, pressing the buttons as the handle node would.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from ltsc_control.core.collision import ArmCollisionModel
from ltsc_control.core.controller import ControllerParams, LearnedTaskSpaceController, Mode
from ltsc_control.core.kinematics import RobotKinematics
from ltsc_control.core.params import from_mapping
from ltsc_control.core.record_library import RecordLibrary
from ltsc_control.core.scenario import load_scenario, target_reached
from ltsc_ftsensor_sim.sensor.force_profile import ForceProfile
from ltsc_ftsensor_sim.sensor.median_filter import MovingMedianFilter
from ltsc_ftsensor_sim.sensor.mini45 import Mini45Model, Mini45Params

ROOT = Path(__file__).resolve().parents[2]
CYCLE = 0.005  # s: 200 Hz keeps the test short; the force integrals do not depend on it


def test_paper_demo_reaches_the_target_collision_free_in_learned_mode() -> None:
    scenario = load_scenario(ROOT / "ltsc_control" / "scenarios" / "paper.yaml")
    profile = ForceProfile.load(
        ROOT / "ltsc_ftsensor_sim" / "config" / "profiles" / "paper_demo.yaml"
    )
    kinematics = RobotKinematics.from_variant(scenario.robot_variant)
    collision = ArmCollisionModel.from_kinematics(kinematics)
    params = ControllerParams.from_mapping({"cycle_time": CYCLE})
    controller = LearnedTaskSpaceController(kinematics, params, scenario.initial_configuration)
    sensor = Mini45Model(
        from_mapping(
            Mini45Params,
            {
                "force_noise_std": [0, 0, 0],
                "torque_noise_std": [0, 0, 0],
                "force_drift_10min": 0.0,
                "torque_drift_10min": 0.0,
            },
        )
    )
    median = MovingMedianFilter.for_rate(1.0 / CYCLE)
    library = RecordLibrary()
    checks: dict[str, tuple[bool, float]] = {}

    def reached_and_clearance() -> tuple[bool, float]:
        state = controller.state
        reached = target_reached(state.tip_position, state.tip_rotation, scenario)
        return reached, collision.clearance(controller.q, scenario.obstacles)

    for k in range(round(profile.duration / CYCLE) + 1):
        t = k * CYCLE
        for event in profile.events_between(t, t + CYCLE):
            if event.value == "red":
                if controller.mode is not Mode.NULL_SPACE:
                    checks["naive end"] = reached_and_clearance()
                controller.toggle_space()
            elif event.value == "green":
                library.add(controller.make_record(round(t * 1e9)))
                controller.set_records(library)
                checks["recorded"] = reached_and_clearance()
            elif event.kind == "mode":
                controller.set_mode(Mode[event.value.upper()])
        measured, saturated = sensor.measure(profile.wrench_at(t), t)
        assert not saturated
        result = controller.step(median.push(measured))
        assert not (result.joint_limit or result.workspace_limit)
    assert controller.mode is Mode.LEARNED and len(library) == 1
    reached, clearance = checks["naive end"]
    assert reached and clearance < -0.08  # naive: at the target, elbow in the sphere
    reached, clearance = checks["recorded"]
    assert reached and clearance > 0.05  # reshaped in null space, pose held
    reached, clearance = reached_and_clearance()
    assert reached and clearance > 0.05  # learned: away and back, still collision-free
    np.testing.assert_allclose(library.records[0].position, scenario.target_position, atol=5e-3)
    assert clearance == pytest.approx(
        collision.clearance(library.records[0].q, scenario.obstacles), abs=0.02
    )
