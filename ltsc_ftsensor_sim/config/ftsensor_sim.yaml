# ftsensor_sim_node: every parameter with its default (declared once in the dataclasses
# named below; `ltsc params defaults` writes this file, a test checks it).
#   ros2 run ltsc_ftsensor_sim ftsensor_sim_node --ros-args --params-file ftsensor_sim.yaml
# '/**/ftsensor_sim' matches the node in any namespace (ltsc launch uses /ltsc).
/**/ftsensor_sim:
  ros__parameters:
    # --- FtSensorSimParams (ltsc_ftsensor_sim.params)
    # applied force: zero (sensor noise only), profile (profile_file over time), topic (the
    # latest handle/applied_wrench, e.g. the GUI's virtual handle) (read-only: set at start-
    # up)
    input_source: zero
    # force profile (YAML/CSV) for input_source profile, played from the first subscriber of
    # handle/wrench on; its button and mode events are forwarded to the controller at their
    # times (read-only: set at start-up)
    profile_file: ''
    # frame_id of the published wrenches (the handle frame) (read-only: set at start-up)
    frame_id: handle
    # with input_source topic: the last handle/applied_wrench older than this counts as no
    # force (zero) [s] (read-only: set at start-up)
    applied_wrench_timeout: 0.2
    # handle/buttons is published on every change and at this rate [Hz] (read-only: set at
    # start-up)
    button_state_rate: 2.0
    # a button press forwarded to the controller fails with a message when the controller's
    # service is not there or does not answer within this time [s] (read-only: set at start-
    # up)
    service_timeout: 2.0
    # after a late wake-up the loop publishes the missed samples (keeping the sample clock)
    # up to this many; beyond, it skips them and counts the skip [samples] (read-only: set
    # at start-up)
    max_catch_up: 100
    # SCHED_FIFO priority of the sensor loop thread (the controller's loop has the same
    # default); 0: normal scheduling. If the system refuses it the node warns and carries on
    # (read-only: set at start-up)
    realtime_priority: 10
    # --- Mini45Params (ltsc_ftsensor_sim.sensor.mini45)
    # ATI Mini45 calibration: sets the range and resolution (read-only: set at start-up)
    calibration: SI-145-5
    # sample rate of the sensor stream (Net F/T: up to 7 kHz) [Hz] (read-only: set at start-
    # up)
    rate_hz: 1000.0
    # white noise standard deviation per sample of Fx, Fy, Fz as measured in the output
    # (with quantize: after rounding, averaged over the load's place on the resolution grid)
    # [N] (read-only: set at start-up)
    force_noise_std: [0.02, 0.02, 0.05]
    # white noise standard deviation per sample of Tx, Ty, Tz as measured in the output (as
    # force_noise_std) [N·m] (read-only: set at start-up)
    torque_noise_std: [0.0005, 0.0005, 0.0005]
    # standard deviation of the force zero drift 10 min after a tare (users report 0.1–0.36
    # N) [N] (read-only: set at start-up)
    force_drift_10min: 0.2
    # standard deviation of the torque zero drift 10 min after a tare (force drift scaled by
    # the torque/force resolution ratio; not published) [N·m] (read-only: set at start-up)
    torque_drift_10min: 0.004
    # correlation time of the Ornstein–Uhlenbeck zero drift [s] (read-only: set at start-up)
    drift_time_constant: 3600.0
    # round each sample to the calibration's resolution (read-only: set at start-up)
    quantize: true
    # seed of the noise and drift generator (same seed, same samples) (read-only: set at
    # start-up)
    seed: 0
    # --- MedianFilterParams (ltsc_ftsensor_sim.sensor.median_filter)
    # moving median window over the handle wrench (100 ms in the paper) [s]; Sec. 2.2
    # (moving median filter) (read-only: set at start-up)
    window_duration: 0.1
