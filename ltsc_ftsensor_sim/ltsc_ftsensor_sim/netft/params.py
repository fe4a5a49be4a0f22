"""Parameters of ``netft_rdt_node``, declared once (defaults, units, bounds). No rclpy here.

``config/netft_rdt.yaml`` lists every default (generated: ``python -m
ltsc_ftsensor_sim.params_yaml``; a test keeps it equal to this class).
"""

from __future__ import annotations

from dataclasses import dataclass

from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import param, validate_fields

from ltsc_ftsensor_sim.netft.rdt import NET_FT_DEFAULT_COUNTS, RDT_PORT, CountsScale


@dataclass(frozen=True)
class NetFtRdtParams:
    """Where the Net F/T is, its calibration, and how its stream becomes handle/wrench_raw."""

    address: str = param(
        "192.168.1.1",
        unit="",
        description="IPv4 address or host name of the Net F/T (ATI's factory default is "
        "192.168.1.1); 127.0.0.1 for the loopback simulator netft_rdt_simulator",
    )
    port: int = param(
        RDT_PORT,
        unit="",
        description="UDP port of the sensor's RDT server (49152 on every Net F/T)",
        minimum=1,
        maximum=65535,
    )
    counts_per_force: float = param(
        NET_FT_DEFAULT_COUNTS,
        unit="counts/N",
        description="counts per newton of the active calibration (cfgcpf in the sensor's "
        "netftapi2.xml when its force unit is N); force = counts / counts_per_force",
        minimum=0.0,
        exclusive_minimum=True,
    )
    counts_per_torque: float = param(
        NET_FT_DEFAULT_COUNTS,
        unit="counts/(N·m)",
        description="counts per newton-metre of the active calibration (cfgcpt when the "
        "torque unit is N·m; × 1000 if it is N·mm); torque = counts / counts_per_torque",
        minimum=0.0,
        exclusive_minimum=True,
    )
    frame_id: str = param(
        "handle",
        unit="",
        description="frame_id of handle/wrench_raw (the sensor frame; the handle frame here)",
    )
    publish_decimation: int = param(
        1,
        unit="records",
        description="publish every n-th record in order (1: every record, at the sensor's "
        "RDT output rate, up to 7 kHz); the others are received and counted, not published",
        minimum=1,
        maximum=1000,
    )
    stale_timeout: float = param(
        0.05,
        unit="s",
        description="no record for this long: the stream is stale (nothing is published, "
        "the diagnostics say STALE, a warning is logged)",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=60.0,
    )
    restart_interval: float = param(
        1.0,
        unit="s",
        description="when the stream goes stale the start command is sent again at once, "
        "then at this interval while it stays stale (the sensor restarted, or another client "
        "took the stream over)",
        minimum=0.01,
        maximum=600.0,
    )
    bias_on_start: bool = param(
        False,
        unit="",
        description="send the sensor's software bias command (0x0042) once streaming has "
        "started: the zero is the load at start-up (leave the handle untouched then)",
    )
    publish_on_error: bool = param(
        False,
        unit="",
        description="also publish records whose status word is not 0 (a sensor error); by "
        "default they are counted and reported but not published",
    )
    status_rate: float = param(
        1.0,
        unit="Hz",
        description="rate of the node's DiagnosticArray on /diagnostics (also sent at once "
        "when the stream goes stale or reports an error)",
        minimum=0.1,
        maximum=100.0,
    )
    receive_buffer: int = param(
        1048576,
        unit="bytes",
        description="UDP receive buffer asked for (SO_RCVBUF; the kernel may grant less, "
        "net.core.rmem_max: the granted size is logged), room for records during a stall",
        minimum=4096,
        maximum=1 << 28,
    )
    realtime_priority: int = param(
        10,
        unit="",
        description="SCHED_FIFO priority of the receive thread (as the controller's loop); "
        "0: normal scheduling. If the system refuses it the node warns and carries on",
        minimum=0,
        maximum=99,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.address.strip() or any(c.isspace() for c in self.address):
            raise ParameterError(
                f"address: expected an IPv4 address or host name, got {self.address!r}"
            )

    def scale(self) -> CountsScale:
        """The counts → SI conversion of this calibration."""
        return CountsScale(self.counts_per_force, self.counts_per_torque).checked()
