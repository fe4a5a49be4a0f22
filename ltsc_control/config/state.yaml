# state_node: every parameter with its default (declared once in the dataclasses
# named below; `ltsc params defaults` writes this file, a test checks it).
#   ros2 run ltsc_control state_node --ros-args --params-file state.yaml
# '/**/state' matches the node in any namespace (ltsc launch uses /ltsc).
/**/state:
  ros__parameters:
    # --- RobotParams (ltsc_control.core.robot_model)
    # which KUKA LBR iiwa: the controller's kinematics, the URDF the GUI bridge publishes on
    # robot_description and draws, the robot the pose library belongs to (a library file for
    # another variant is refused) (read-only: set at start-up)
    robot_variant: iiwa14_r820
    # rigid endoscope length, flange to the controlled tip frame [m] (read-only: set at
    # start-up)
    endoscope_length: 0.3
    # --- StateNodeParams (ltsc_control.nodes.state_node)
    # pose library file (YAML), written after every change and read at start; empty:
    # $XDG_STATE_HOME/ltsc/pose_library.yaml (~/.local/state/ltsc/...)
    library_file: ''
    # --- RecordThresholds (ltsc_control.core.records)
    # too close if the tip positions are nearer than this (Euclidean) [m]; Eq. (1)
    position_threshold: 0.15
    # too close if ||I - R_a^T R_b||_F is below this (0.73 ~ 30 deg) [1 (Frobenius norm)];
    # Eq. (1)
    rotation_threshold: 0.73
