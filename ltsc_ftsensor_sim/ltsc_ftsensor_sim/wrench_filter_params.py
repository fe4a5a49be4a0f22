"""Parameters of ``wrench_filter_node`` itself (its plumbing), declared once. No rclpy here.

The node declares these together with the stage's ``WrenchFilterParams`` (input rate,
stale timeout) and ``MedianFilterParams`` (window) as one flat parameter set;
``config/wrench_filter.yaml`` lists every default (generated: ``python -m
ltsc_ftsensor_sim.params_yaml``; a test keeps it equal to the classes).
"""

from __future__ import annotations

from dataclasses import dataclass

from ltsc_control.core.params import param, validate_fields


@dataclass(frozen=True)
class WrenchFilterNodeParams:
    """How the node takes the raw stream, publishes and reports."""

    frame_id: str = param(
        "",
        unit="",
        description="frame_id of handle/wrench; empty: the frame_id of each input sample "
        "(e.g. a driver's netft_link), unchanged",
    )
    poll_period: float = param(
        0.001,
        unit="s",
        description="the filter thread wakes up at this period and takes every pending "
        "input sample (raw, without an executor); the latency it adds is at most this",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=0.1,
    )
    input_depth: int = param(
        100,
        unit="samples",
        description="history of the input subscription (best effort): samples kept between "
        "two wake-ups; 100 covers a 14 ms stall at 7 kHz",
        minimum=1,
        maximum=10000,
    )
    output_decimation: int = param(
        1,
        unit="samples",
        description="publish the filtered wrench after every n-th accepted input sample (1: "
        "every sample; e.g. 7 turns a 7 kHz input into 1 kHz); every sample enters the median",
        minimum=1,
        maximum=1000,
    )
    status_rate: float = param(
        1.0,
        unit="Hz",
        description="rate of the node's DiagnosticArray on /diagnostics (also sent at once "
        "when the input goes stale or comes back)",
        minimum=0.1,
        maximum=100.0,
    )
    rate_tolerance: float = param(
        0.25,
        unit="",
        description="warn when the measured input rate differs from input_rate_hz by more "
        "than this fraction (the median window would then not span window_duration)",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=10.0,
    )
    realtime_priority: int = param(
        10,
        unit="",
        description="SCHED_FIFO priority of the filter thread (as the controller's loop); 0: "
        "normal scheduling. If the system refuses it the node warns and carries on",
        minimum=0,
        maximum=99,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
