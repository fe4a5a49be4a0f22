"""Parameters of the handle simulator node itself, declared once (defaults, units, bounds).

The node declares these together with the sensor layer's ``MedianFilterParams`` (filter
window) and ``Mini45Params`` (sample rate ``rate_hz``, calibration, noise, drift) as one
flat parameter set;
``config/ftsensor_sim.yaml`` lists every default of all three (a test checks they agree).
No rclpy here.
"""

from __future__ import annotations

from dataclasses import dataclass

from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import param, validate_fields

INPUT_SOURCES = ("zero", "profile", "topic")


@dataclass(frozen=True)
class FtSensorSimParams:
    """Where the applied force comes from, how fast the sensor streams, how buttons forward."""

    input_source: str = param(
        "zero",
        unit="",
        description="applied force: zero (sensor noise only), profile (profile_file over "
        "time), topic (the latest handle/applied_wrench, e.g. the GUI's virtual handle)",
        choices=INPUT_SOURCES,
    )
    profile_file: str = param(
        "",
        unit="",
        description="force profile (YAML/CSV) for input_source profile, played from the "
        "first subscriber of handle/wrench on; its button and mode events are forwarded to "
        "the controller at their times",
    )
    frame_id: str = param(
        "handle",
        unit="",
        description="frame_id of the published wrenches (the handle frame)",
    )
    applied_wrench_timeout: float = param(
        0.2,
        unit="s",
        description="with input_source topic: the last handle/applied_wrench older than this "
        "counts as no force (zero)",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=60.0,
    )
    button_state_rate: float = param(
        2.0,
        unit="Hz",
        description="handle/buttons is published on every change and at this rate",
        minimum=0.1,
        maximum=100.0,
    )
    service_timeout: float = param(
        2.0,
        unit="s",
        description="a button press forwarded to the controller fails with a message when "
        "the controller's service is not there or does not answer within this time",
        minimum=0.0,
        exclusive_minimum=True,
        maximum=60.0,
    )
    max_catch_up: int = param(
        100,
        unit="samples",
        description="after a late wake-up the loop publishes the missed samples (keeping the "
        "sample clock) up to this many; beyond, it skips them and counts the skip",
        minimum=0,
        maximum=10000,
    )

    realtime_priority: int = param(
        10,
        unit="",
        description="SCHED_FIFO priority of the sensor loop thread (the controller's loop "
        "has the same default); 0: normal scheduling. If the system refuses it the node "
        "warns and carries on",
        minimum=0,
        maximum=99,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.input_source == "profile" and not self.profile_file:
            raise ParameterError("profile_file: input_source 'profile' needs a profile file")
