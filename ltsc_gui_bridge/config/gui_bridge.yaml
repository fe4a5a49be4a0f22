# gui_bridge_node: every parameter with its default (declared once in the dataclasses
# named below; `ltsc params defaults` writes this file, a test checks it).
#   ros2 run ltsc_gui_bridge gui_bridge_node --ros-args --params-file gui_bridge.yaml
# '/**/gui_bridge' matches the node in any namespace (ltsc launch uses /ltsc).
/**/gui_bridge:
  ros__parameters:
    # --- RobotParams (ltsc_control.core.robot_model)
    # which KUKA LBR iiwa: the controller's kinematics, the URDF the GUI bridge publishes on
    # robot_description and draws, the robot the pose library belongs to (a library file for
    # another variant is refused) (read-only: set at start-up)
    robot_variant: iiwa14_r820
    # rigid endoscope length, flange to the controlled tip frame [m] (read-only: set at
    # start-up)
    endoscope_length: 0.3
    # --- ScenarioParams (ltsc_control.core.scenario)
    # scenario YAML: target pose, obstacles, initial configuration (the controller's
    # target_reached / in_collision and start, the GUI's scene); package://<pkg>/<path> is
    # looked up in the package; empty: none (read-only: set at start-up)
    scenario_file: package://ltsc_control/scenarios/paper.yaml
    # --- GuiBridgeParams (ltsc_gui_bridge.params)
    # rate of the markers topic and of the browser scene updates [Hz] (read-only: set at
    # start-up)
    visualization_rate: 30.0
    # number of tip positions kept in the tip trail [points] (read-only: set at start-up)
    trail_length: 400
    # a tip position joins the trail when it is this far from the last one [m] (read-only:
    # set at start-up)
    trail_min_step: 0.002
    # a longer tip step between two updates is a jump (set_configuration, scenario reset),
    # not motion: the trail starts anew [m] (read-only: set at start-up)
    trail_max_jump: 0.05
    # length of the axes drawn for each recorded pose [m] (read-only: set at start-up)
    record_axes_length: 0.06
    # serve the browser GUI (false: ROS topics only, e.g. for RViz) (read-only: set at
    # start-up)
    gui_enabled: true
    # address the browser GUI listens on (127.0.0.1: this machine only) (read-only: set at
    # start-up)
    gui_host: 127.0.0.1
    # TCP port of the browser GUI; 0 picks a free one (printed at start) (read-only: set at
    # start-up)
    gui_port: 8080
    # a service call from the GUI fails with a message after this time [s] (read-only: set
    # at start-up)
    service_timeout: 5.0
    # the GUI reports the controller as silent after this long without status [s] (read-
    # only: set at start-up)
    status_timeout: 1.0
    # spring constant of the virtual handle: force per displacement from rest [N/m]; f = k_f
    # Δp (read-only: set at start-up)
    handle_stiffness: 250.0
    # torsion constant of the virtual handle: torque per rotation from rest (rotation
    # vector) [N·m/rad]; τ = k_τ θ u (read-only: set at start-up)
    handle_torque_stiffness: 3.0
    # the virtual handle's force norm is capped here (direction kept) [N] (read-only: set at
    # start-up)
    handle_max_force: 60.0
    # the virtual handle's torque norm is capped here (direction kept) [N·m] (read-only: set
    # at start-up)
    handle_max_torque: 3.0
    # rate of handle/applied_wrench while the virtual handle is held [Hz] (read-only: set at
    # start-up)
    handle_publish_rate: 100.0
    # rest position of the virtual handle in the base frame (where it is drawn) [m] (read-
    # only: set at start-up)
    handle_position: [0.25, -0.65, 0.35]
    # roll, pitch, yaw of the handle frame in the base frame (the same as the controller's);
    # the gizmo's axes are the handle axes [rad] (read-only: set at start-up)
    handle_rotation_rpy: [0.0, 0.0, 0.0]
    # frame_id written into handle/applied_wrench (read-only: set at start-up)
    handle_frame_id: handle
    # size of the virtual handle gizmo in the 3D scene [m] (read-only: set at start-up)
    handle_scale: 0.25
