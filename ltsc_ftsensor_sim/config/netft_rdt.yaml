# netft_rdt_node: every parameter with its default (declared once in the dataclasses
# named below; `ltsc params defaults` writes this file, a test checks it).
#   ros2 run ltsc_ftsensor_sim netft_rdt_node --ros-args --params-file netft_rdt.yaml
# '/**/netft_rdt' matches the node in any namespace (ltsc launch uses /ltsc).
/**/netft_rdt:
  ros__parameters:
    # --- NetFtRdtParams (ltsc_ftsensor_sim.netft.params)
    # IPv4 address or host name of the Net F/T (ATI's factory default is 192.168.1.1);
    # 127.0.0.1 for the loopback simulator netft_rdt_simulator (read-only: set at start-up)
    address: 192.168.1.1
    # UDP port of the sensor's RDT server (49152 on every Net F/T) (read-only: set at start-
    # up)
    port: 49152
    # counts per newton of the active calibration (cfgcpf in the sensor's netftapi2.xml when
    # its force unit is N); force = counts / counts_per_force [counts/N] (read-only: set at
    # start-up)
    counts_per_force: 1000000.0
    # counts per newton-metre of the active calibration (cfgcpt when the torque unit is N·m;
    # × 1000 if it is N·mm); torque = counts / counts_per_torque [counts/(N·m)] (read-only:
    # set at start-up)
    counts_per_torque: 1000000.0
    # frame_id of handle/wrench_raw (the sensor frame; the handle frame here) (read-only:
    # set at start-up)
    frame_id: handle
    # publish every n-th record in order (1: every record, at the sensor's RDT output rate,
    # up to 7 kHz); the others are received and counted, not published [records] (read-only:
    # set at start-up)
    publish_decimation: 1
    # no record for this long: the stream is stale (nothing is published, the diagnostics
    # say STALE, a warning is logged) [s] (read-only: set at start-up)
    stale_timeout: 0.05
    # when the stream goes stale the start command is sent again at once, then at this
    # interval while it stays stale (the sensor restarted, or another client took the stream
    # over) [s] (read-only: set at start-up)
    restart_interval: 1.0
    # send the sensor's software bias command (0x0042) once streaming has started: the zero
    # is the load at start-up (leave the handle untouched then) (read-only: set at start-up)
    bias_on_start: false
    # also publish records whose status word is not 0 (a sensor error); by default they are
    # counted and reported but not published (read-only: set at start-up)
    publish_on_error: false
    # rate of the node's DiagnosticArray on /diagnostics (also sent at once when the stream
    # goes stale or reports an error) [Hz] (read-only: set at start-up)
    status_rate: 1.0
    # UDP receive buffer asked for (SO_RCVBUF; the kernel may grant less, net.core.rmem_max:
    # the granted size is logged), room for records during a stall [bytes] (read-only: set
    # at start-up)
    receive_buffer: 1048576
    # SCHED_FIFO priority of the receive thread (as the controller's loop); 0: normal
    # scheduling. If the system refuses it the node warns and carries on (read-only: set at
    # start-up)
    realtime_priority: 10
