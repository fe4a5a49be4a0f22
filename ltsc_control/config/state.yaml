# state_node: every parameter with its default (declared once in the dataclasses
# named below; a test checks that the file and the declarations agree).
#   ros2 run ltsc_control state_node --ros-args --params-file state.yaml
# '/**/state' matches the node in any namespace (ltsc launch uses /ltsc).
/**/state:
  ros__parameters:
    # --- StateNodeParams (ltsc_control.nodes.state_node)
    # pose library file (YAML), written after every change and read at start; empty:
    # $XDG_STATE_HOME/ltsc/pose_library.yaml (~/.local/state/ltsc/...)
    library_file: ''
    # robot the records belong to; a file for another variant is refused
    robot_variant: iiwa14_r820
    # --- RecordThresholds (ltsc_control.core.records)
    # too close if the tip positions are nearer than this (Euclidean) [m]; Eq. (1)
    position_threshold: 0.15
    # too close if ||I - R_a^T R_b||_F is below this (0.73 ~ 30 deg) [1 (Frobenius norm)];
    # Eq. (1)
    rotation_threshold: 0.73
