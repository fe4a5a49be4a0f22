# wrench_filter_node: every parameter with its default (declared once in the dataclasses
# named below; `ltsc params defaults` writes this file, a test checks it).
#   ros2 run ltsc_ftsensor_sim wrench_filter_node --ros-args --params-file wrench_filter.yaml
# '/**/wrench_filter' matches the node in any namespace (ltsc launch uses /ltsc).
/**/wrench_filter:
  ros__parameters:
    # --- WrenchFilterNodeParams (ltsc_ftsensor_sim.wrench_filter_params)
    # frame_id of handle/wrench; empty: the frame_id of each input sample (e.g. a driver's
    # netft_link), unchanged (read-only: set at start-up)
    frame_id: ''
    # the filter thread wakes up at this period and takes every pending input sample (raw,
    # without an executor); the latency it adds is at most this [s] (read-only: set at
    # start-up)
    poll_period: 0.001
    # history of the input subscription (best effort): samples kept between two wake-ups;
    # 100 covers a 14 ms stall at 7 kHz [samples] (read-only: set at start-up)
    input_depth: 100
    # publish the filtered wrench after every n-th accepted input sample (1: every sample;
    # e.g. 7 turns a 7 kHz input into 1 kHz); every sample enters the median [samples]
    # (read-only: set at start-up)
    output_decimation: 1
    # rate of the node's DiagnosticArray on /diagnostics (also sent at once when the input
    # goes stale or comes back) [Hz] (read-only: set at start-up)
    status_rate: 1.0
    # warn when the measured input rate differs from input_rate_hz by more than this
    # fraction (the median window would then not span window_duration) (read-only: set at
    # start-up)
    rate_tolerance: 0.25
    # SCHED_FIFO priority of the filter thread (as the controller's loop); 0: normal
    # scheduling. If the system refuses it the node warns and carries on (read-only: set at
    # start-up)
    realtime_priority: 10
    # --- WrenchFilterParams (ltsc_ftsensor_sim.sensor.wrench_filter)
    # sample rate of the raw wrench stream; the median window is round(window_duration ·
    # input_rate_hz) samples (100 at 1 kHz, 700 at the Net F/T's 7 kHz) [Hz] (read-only: set
    # at start-up)
    input_rate_hz: 1000.0
    # no finite raw sample for this long: the input is stale (nothing is published, the
    # stale state is reported, the median window starts again) [s] (read-only: set at start-
    # up)
    stale_timeout: 0.05
    # --- MedianFilterParams (ltsc_ftsensor_sim.sensor.median_filter)
    # moving median window over the handle wrench (100 ms in the paper) [s]; Sec. 2.2
    # (moving median filter) (read-only: set at start-up)
    window_duration: 0.1
