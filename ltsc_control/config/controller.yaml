# controller_node: every parameter with its default (declared once in the dataclasses
# named below; `ltsc params defaults` writes this file, a test checks it).
#   ros2 run ltsc_control controller_node --ros-args --params-file controller.yaml
# '/**/controller' matches the node in any namespace (ltsc launch uses /ltsc).
/**/controller:
  ros__parameters:
    # --- ControllerParams (ltsc_control.core.controller)
    # commands stay this far inside the URDF position limits [°]; q_min + m <= q_cmd <=
    # q_max - m
    joint_limit_margin_deg: 2.0
    # fraction of the URDF joint velocity limits allowed [1]; |q̇_i| <= fraction · v_max_i
    velocity_limit_fraction: 1.0
    # uniform: scale the whole q̇ (direction kept); per_joint: clip each joint
    velocity_limit_mode: uniform
    # keep the tip inside the axis-aligned workspace box
    workspace_box_enabled: true
    # lower corner of the workspace box (x, y, z), base frame [m]
    workspace_box_min: [-1.0, -1.0, 0.05]
    # upper corner of the workspace box (x, y, z), base frame [m]
    workspace_box_max: [1.0, 1.0, 1.7]
    # keep the tip inside the workspace sphere
    workspace_sphere_enabled: false
    # centre of the workspace sphere (x, y, z), base frame [m]
    workspace_sphere_center: [0.0, 0.0, 0.36]
    # radius of the workspace sphere [m]
    workspace_sphere_radius: 1.2
    # c_p: commanded tip speed per handle force (paper unit, converted to m) [mm/(N·s)];
    # v_cmd = c_p f
    force_gain_mm_per_n_s: 1.4
    # c_o: commanded tip angular speed per handle torque (converted to rad) [°/(N·m·s)];
    # ω_cmd = c_o τ
    torque_gain_deg_per_n_m_s: 1.0
    # saturation of |v_cmd| (norm, direction kept) [m/s]; |v_cmd| <= 0.035 m/s
    max_linear_speed: 0.035
    # saturation of |ω_cmd| (norm, direction kept) [rad/s]; |ω_cmd| <= 0.026 rad/s
    max_angular_speed: 0.026
    # roll, pitch, yaw of the handle (sensor) frame in the base frame [rad]; [f; τ]_base =
    # blockdiag(R, R) [f; τ]_handle
    handle_rotation_rpy: [0.0, 0.0, 0.0]
    # which KUKA LBR iiwa: the controller's kinematics, the URDF the GUI bridge publishes on
    # robot_description and draws, the robot the pose library belongs to (a library file for
    # another variant is refused) (read-only: set at start-up)
    robot_variant: iiwa14_r820
    # rigid endoscope length, flange to the controlled tip frame [m] (read-only: set at
    # start-up)
    endoscope_length: 0.3
    # Ts, control period (ideal tracking integrates q̇ over it) [s]; Eq. (2)-(3): q_cmd = q̂
    # + Ts q̇
    cycle_time: 0.001
    # λ of the damped pseudo-inverse J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹ [1 (m and rad mixed, as J)]; Eq.
    # (2)
    damping: 0.001
    # λ_N of the pseudo-inverse in the null-space projector N = I − J⁺_N J. The method
    # writes N with the task's J⁺ (λ = damping); then null-space motion leaks into the tip
    # by λ²/σ per unit (≈ 1e-5 relative here). A smaller λ_N makes N an (almost) exact
    # projector so the primary task is not disturbed; set it equal to damping for the
    # literal reading [1 (m and rad mixed, as J)]; Eq. (4): N = I − J⁺ J
    null_space_damping: 1.0e-06
    # w1, tuning weight of the learned objective [m]; Eq. (5)
    learned_w1: 0.07
    # w2, keeps the learned objective bounded at the record position [m]; Eq. (5)
    learned_w2: 0.06
    # the joints Eq. (5)'s gradient is taken in. normalised: u = q ⊘ q_range, z = −∇_u f = 2
    # g (q*_rec − q) ⊘ q_range (rad/s, a joint velocity; 90 % return to a record in ≈ 11 s);
    # joint: the literal −∇_q f = 2 g (q*_rec − q) ⊘ q_range² (1/s; ≈ 67 s, q̇_max never
    # acts). See docs/method.md; Eq. (4)-(5)
    learned_gradient: normalised
    # q̇_max of Eq. (5); also bounds every joint of q̇_LRN and of the null-space reshaping
    # velocity [°/s]; Eq. (4)-(5)
    qdot_max_deg_s: 30.0
    # c_ns: joint velocity per elbow torque J_elbowᵀ f in null-space mode [rad/(N·m·s)]; q̇
    # = c_ns N J_elbowᵀ f
    null_space_gain: 0.05
    # K_p of the feedback holding the tip position in null-space mode [1/s]; ẋ_hold = K_p
    # (p_hold - p)
    null_space_position_gain: 2.0
    # K_o of the feedback holding the tip orientation in null-space mode [1/s]; ω_hold = K_o
    # log3(R_hold Rᵀ)
    null_space_orientation_gain: 2.0
    # --- RecordThresholds (ltsc_control.core.records)
    # too close if the tip positions are nearer than this (Euclidean) [m]; Eq. (1)
    position_threshold: 0.15
    # too close if ||I - R_a^T R_b||_F is below this (0.73 ~ 30 deg) [1 (Frobenius norm)];
    # Eq. (1)
    rotation_threshold: 0.73
    # --- ScenarioParams (ltsc_control.core.scenario)
    # scenario YAML: target pose, obstacles, initial configuration (the controller's
    # target_reached / in_collision and start, the GUI's scene); package://<pkg>/<path> is
    # looked up in the package; empty: none
    scenario_file: package://ltsc_control/scenarios/paper.yaml
    # --- ControllerNodeParams (ltsc_control.nodes.controller_node)
    # q̂ at start when no scenario is loaded (the scenario's initial configuration
    # otherwise) [rad] (read-only: set at start-up)
    initial_configuration: [0.0, 0.5236, 0.0, -1.5708, 0.0, 1.0472, 0.0]
    # watchdog: no fresh finite handle/wrench for this long -> zero twist, input_stale [s]
    wrench_timeout: 0.05
    # rate of ee_pose (tip pose); at or above the loop rate: every cycle (joint_states
    # carries every cycle; 250 Hz saves ~5 % of a core here) [Hz]
    ee_pose_rate: 250.0
    # rate of status (ControllerStatus) [Hz]
    status_rate: 100.0
    # window of the loop statistics in status (rate, p50/p99/max period) [s] (read-only: set
    # at start-up)
    stats_window: 1.0
    # a loop period longer than this counts as an overrun [s]
    overrun_threshold: 0.0015
    # SCHED_FIFO priority of the control thread; 0: normal scheduling. If the system refuses
    # it the node warns and carries on (read-only: set at start-up)
    realtime_priority: 10
    # Python's thread switch interval (sys.setswitchinterval), so the loop thread gets the
    # GIL promptly; 0: leave Python's default (0.005 s) [s] (read-only: set at start-up)
    switch_interval: 0.0002
    # executor for subscriptions and services: events (rclpy.experimental.EventsExecutor,
    # lower CPU) or single_threaded (read-only: set at start-up)
    executor: events
    # how long record_pose waits for the state node's state/add_record reply [s]
    state_service_timeout: 2.0
    # publish the URDF on robot_description (latched); normally the GUI bridge does it
    # (read-only: set at start-up)
    publish_robot_description: false
