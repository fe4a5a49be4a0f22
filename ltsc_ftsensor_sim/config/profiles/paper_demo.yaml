# A scripted operator for the paper scenario (ltsc_control/scenarios/paper.yaml), from the
# scenario's initial configuration, with the default controller parameters (c_p = 1.4
# mm/(N·s), c_o = 1 deg/(N·m·s), c_ns = 0.05 rad/(N·m·s)) and the handle frame aligned
# with the base frame (handle_rotation_rpy = 0):
#   1 - 16.5 s  naive task space: push straight at the target (15.9 N, 1.0 N·m for 15 s of
#               force integral: 0.334 m and 15 deg); the elbow ends inside the sphere
#   17 s        red: null space control
#   17.5 - 31 s push the elbow out and away (20 N along +x+y-z) for 13 s: ~0.1 m clear
#   31.5 s      green: record the pose and the collision-free configuration
#   32 s        red: back to task space; 32.5 s: learned task space
#   33 - 48.5 s move back towards the start; 49.5 - 65 s come back to the target
#   70 s        end (zero force is held)
# Open loop: sensor noise and zero drift move the end point by a few mm (the cone's
# tolerance is 5 mm). Tuned with LearnedTaskSpaceController; tests/sensor/test_force_profile.py
# replays it.
format: ltsc-force-profile
version: 1
description: paper scenario - naive to the target, reshape in null space, record, learned away and back
interpolation: linear
keyframes:                                                # t in s, force N, torque N·m
  - {t: 0.0, force: [0.0, 0.0, 0.0]}
  - {t: 1.0, force: [0.0, 0.0, 0.0]}
  - {t: 1.5, force: [-2.4, -15.714, -0.463], torque: [0.8106, -0.4451, -0.38]}
  - {t: 16.0, force: [-2.4, -15.714, -0.463], torque: [0.8106, -0.4451, -0.38]}
  - {t: 16.5, force: [0.0, 0.0, 0.0]}
  - {t: 17.5, force: [0.0, 0.0, 0.0]}
  - {t: 18.0, force: [13.53, 11.47, -9.24]}               # on the elbow, in null space
  - {t: 30.5, force: [13.53, 11.47, -9.24]}
  - {t: 31.0, force: [0.0, 0.0, 0.0]}
  - {t: 33.0, force: [0.0, 0.0, 0.0]}
  - {t: 33.5, force: [2.4, 15.714, 0.463], torque: [-0.8106, 0.4451, 0.38]}
  - {t: 48.0, force: [2.4, 15.714, 0.463], torque: [-0.8106, 0.4451, 0.38]}
  - {t: 48.5, force: [0.0, 0.0, 0.0]}
  - {t: 49.5, force: [0.0, 0.0, 0.0]}
  - {t: 50.0, force: [-2.4, -15.714, -0.463], torque: [0.8106, -0.4451, -0.38]}
  - {t: 64.5, force: [-2.4, -15.714, -0.463], torque: [0.8106, -0.4451, -0.38]}
  - {t: 65.0, force: [0.0, 0.0, 0.0]}
  - {t: 70.0, force: [0.0, 0.0, 0.0]}
events:
  - {t: 17.0, button: red}
  - {t: 31.5, button: green}
  - {t: 32.0, button: red}
  - {t: 32.5, mode: learned}
