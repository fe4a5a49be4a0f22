# The study task of the paper (Fig. 1): move the endoscope tip from the predefined initial
# configuration to the target pose (the cone) with an arm shape that does not collide with
# the obstacles (the red spheres).
#
# Designed on the iiwa14_r820 + 0.3 m endoscope (ltsc_control.core.robot_model.build_urdf) and
# checked by tests/core/test_scenario.py:
# - pure naive task space control (Eq. 2, damped pseudo-inverse, no null-space term) driven
#   straight at the target ends with the elbow (origin of iiwa_joint_4) about 2.3 cm from the
#   centre of the first sphere, i.e. ~3.7 cm inside it, whatever the order in which the
#   operator translates and rotates;
# - a self-motion at the target pose (null space, elbow turned towards +x/+y) clears both
#   spheres after ~40 deg of joint motion; reference_configuration is such a configuration,
#   ~12 cm clear of the spheres. The second sphere blocks the opposite self-motion, so the
#   operator has to reshape the arm the right way round.
# The target is 0.334 m from the initial tip position and turned by 15 deg: about 10 s at the
# 0.035 m/s speed limit.
format: ltsc-scenario
version: 1
name: paper
description: >-
  Move the endoscope 0.33 m sideways and turn it by 15 deg. Naive task space motion drives
  the elbow into the sphere above it; reshape the arm in null space (elbow outwards) to reach
  the target without collision.
robot_variant: iiwa14_r820
endoscope_length: 0.3          # m
initial_configuration_deg: [0.0, 30.0, 0.0, -90.0, 0.0, 60.0, 0.0]
target:
  position: [0.506, -0.33, 0.088]               # m, base frame iiwa_link_0
  orientation: [0.0496, 0.9914, 0.1058, 0.0581]  # quaternion x y z w, base frame
  position_tolerance: 0.005                     # m
  angle_tolerance_deg: 2.0                      # deg
obstacles:                                      # m, base frame
  - {center: [0.18, -0.19, 0.70], radius: 0.06}  # where naive control puts the elbow
  - {center: [0.07, -0.35, 0.58], radius: 0.07}  # blocks reshaping the elbow inwards
reference_configuration_deg: [-5.71, 58.85, -70.2, -79.34, 64.95, 88.91, -71.34]
