"""The simulated person's parameters: nominal values (``OperatorParams``) and the population
they are drawn from (``OperatorPopulation``), each with its unit.

A participant is one draw: :meth:`OperatorPopulation.draw` turns a seed into an
:class:`OperatorParams` (the same seed, the same person). The ranges are those of the
literature on hand-guided manipulation and of the issue (human push 15–25 N, reaction delay
150–300 ms, physiological tremor 8–12 Hz and a fraction of a newton); where a figure is a
modelling choice the description says so. None is tuned to favour one control mode: the
same person does P, N and L.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from statistics import NormalDist
from typing import Any, Literal

import numpy as np
from ltsc_control.core import params as _params
from ltsc_control.core.errors import ParameterError
from ltsc_control.core.params import param, validate_fields

DistributionKind = Literal["uniform", "normal", "fixed"]

TASK_VARYING: tuple[str, ...] = (
    "max_force",
    "max_torque",
    "position_gain",
    "orientation_gain",
    "decision_time",
    "null_space_force_fraction",
    "null_space_aim_error_deg",
    "clearance_margin",
    "patience",
    "watch_time",
    "overshoot_lapse",
)
"""The figures of a person that vary from task to task (see ``task_variability``)."""


@dataclass(frozen=True)
class OperatorParams:
    """One simulated person at the handle (nominal values: the population's centre)."""

    max_force: float = param(
        20.0,
        unit="N",
        description="largest handle force the person applies (the push saturates here, "
        "direction kept)",
        minimum=1.0,
        maximum=100.0,
    )
    max_torque: float = param(
        1.5,
        unit="N·m",
        description="largest handle torque the person applies (saturation, direction kept); "
        "1.49 N·m gives the controller's 0.026 rad/s at c_o = 1 °/(N·m·s)",
        minimum=0.05,
        maximum=5.0,
    )
    position_gain: float = param(
        1000.0,
        unit="N/m",
        description="force per metre of tip-to-target distance the person pushes with "
        "(f = K e below the saturation: how early the person eases off, max_force / K "
        "from the target)",
        minimum=1.0,
    )
    orientation_gain: float = param(
        40.0,
        unit="N·m/rad",
        description="torque per radian of tip-to-target rotation (τ = K_o log3(R* Rᵀ))",
        minimum=0.1,
    )
    reaction_delay: float = param(
        0.2,
        unit="s",
        description="sensorimotor delay: the person acts on what the GUI showed this long "
        "ago (visual feedback loop)",
        minimum=0.0,
        maximum=2.0,
    )
    muscle_time_constant: float = param(
        0.07,
        unit="s",
        description="first-order lag from the intended to the applied wrench (muscle "
        "activation and arm dynamics)",
        minimum=0.001,
        maximum=1.0,
    )
    decision_time: float = param(
        0.4,
        unit="s",
        description="from seeing a situation (cone green, collision, clear) to pressing a "
        "button, on top of the reaction delay (choice reaction and thumb movement)",
        minimum=0.0,
        maximum=5.0,
    )
    tremor_frequency: float = param(
        10.0,
        unit="Hz",
        description="centre of the physiological tremor band (1 Hz wide: f ± 0.5 Hz)",
        minimum=1.0,
        maximum=40.0,
    )
    tremor_amplitude: float = param(
        0.2,
        unit="N",
        description="RMS tremor force per axis (band-limited Gaussian around the tremor "
        "frequency); torque tremor is this times grip_radius",
        minimum=0.0,
        maximum=5.0,
    )
    force_noise: float = param(
        0.1,
        unit="N",
        description="RMS of the additive, low-frequency force noise per axis (unsteadiness "
        "of a resting hand); torque noise is this times grip_radius",
        minimum=0.0,
        maximum=5.0,
    )
    force_noise_fraction: float = param(
        0.05,
        unit="1",
        description="signal-dependent motor noise: RMS per axis as a fraction of the "
        "intended force (and torque) magnitude",
        minimum=0.0,
        maximum=0.5,
    )
    noise_bandwidth: float = param(
        2.0,
        unit="Hz",
        description="cut-off of the low-frequency noises (second-order low-pass)",
        minimum=0.1,
        maximum=50.0,
    )
    grip_radius: float = param(
        0.04,
        unit="m",
        description="lever from force to torque noise at the handle grip (modelling choice)",
        minimum=0.0,
        maximum=0.2,
    )
    overshoot_probability: float = param(
        0.3,
        unit="1",
        description="chance per approach that the person keeps pushing too long once within "
        "overshoot_radius of the target (a lapse), then corrects",
        minimum=0.0,
        maximum=1.0,
    )
    overshoot_lapse: float = param(
        0.3,
        unit="s",
        description="how long the intended wrench stays frozen in such a lapse",
        minimum=0.0,
        maximum=5.0,
    )
    overshoot_radius: float = param(
        0.03,
        unit="m",
        description="distance to the target within which a lapse can start",
        minimum=0.0,
        maximum=0.5,
    )
    null_space_force_fraction: float = param(
        0.85,
        unit="1",
        description="the force the person reshapes the arm with in null space (along the "
        "elbow's self-motion), as a fraction of max_force",
        minimum=0.0,
        maximum=1.0,
    )
    null_space_aim_error_deg: float = param(
        15.0,
        unit="°",
        description="angle between the person's null-space push and the elbow's "
        "self-motion direction (only the component along it moves the arm)",
        minimum=0.0,
        maximum=80.0,
    )
    clearance_margin: float = param(
        0.02,
        unit="m",
        description="in null space the person reshapes until the arm is this far from every "
        "obstacle (what 'clearly free' looks like to them)",
        minimum=0.0,
        maximum=0.3,
    )
    direction_check_time: float = param(
        0.8,
        unit="s",
        description="after this long pushing in null space, a person who sees the clearance "
        "shrink pushes the other way",
        minimum=0.05,
        maximum=10.0,
    )
    patience: float = param(
        4.0,
        unit="s",
        description="in learned mode at the target but in collision, how long the person is "
        "willing to watch the arm reshape itself before reshaping it by hand (switching "
        "earlier when the visible rate says it will take longer)",
        minimum=0.0,
        maximum=60.0,
    )
    watch_time: float = param(
        0.5,
        unit="s",
        description="how long the person watches the arm (learned mode) before judging "
        "whether it clears by itself; the rate is estimated over this window",
        minimum=0.05,
        maximum=5.0,
    )

    task_variability: float = param(
        0.1,
        unit="1",
        description="from one task to the next a person is not the same: the figures in "
        "TASK_VARYING are scaled per task by exp(v z), z ~ N(0, 1) (v: about their coefficient "
        "of variation; reaction delay, muscle lag, tremor and noise stay the person's)",
        minimum=0.0,
        maximum=0.5,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    def for_task(self, rng: np.random.Generator) -> OperatorParams:
        """The person in one task: each TASK_VARYING figure scaled by exp(v z), clipped to
        its declared bounds (one normal draw per figure, in TASK_VARYING order)."""
        infos = {info.name: info for info in _params.describe(OperatorParams)}
        values = _params.to_mapping(self)
        for name in TASK_VARYING:
            value = values[name] * math.exp(self.task_variability * float(rng.standard_normal()))
            info = infos[name]
            if info.minimum is not None:
                value = max(value, info.minimum)
            if info.maximum is not None:
                value = min(value, info.maximum)
            values[name] = value
        return OperatorParams.from_mapping(values)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None = None) -> OperatorParams:
        """Validated parameters from a mapping; ParameterError names the parameter."""
        return _params.from_mapping(cls, values)

    @property
    def null_space_force(self) -> float:
        """The null-space push, N."""
        return self.null_space_force_fraction * self.max_force

    @property
    def null_space_aim_error(self) -> float:
        """null_space_aim_error_deg in rad."""
        return math.radians(self.null_space_aim_error_deg)


@dataclass(frozen=True)
class Distribution:
    """How one parameter varies between people.

    kind: ``uniform`` on [a, b]; ``normal`` with mean a and standard deviation b, clipped to
    [low, high]; ``fixed`` at a (the same for everyone).
    """

    kind: DistributionKind
    a: float
    b: float = 0.0
    low: float = -math.inf
    high: float = math.inf

    def __post_init__(self) -> None:
        if self.kind not in ("uniform", "normal", "fixed"):
            raise ParameterError(f"distribution kind: uniform, normal or fixed, got {self.kind!r}")
        if self.kind == "uniform" and not self.a <= self.b:
            raise ParameterError(f"uniform distribution: needs a <= b, got [{self.a}, {self.b}]")
        if self.kind == "normal" and not self.b >= 0.0:
            raise ParameterError(f"normal distribution: needs std >= 0, got {self.b}")

    def draw(self, rng: np.random.Generator) -> float:
        """One value (a draw is made for every kind, so the stream does not depend on it)."""
        z = float(rng.random())
        if self.kind == "uniform":
            return self.a + (self.b - self.a) * z
        if self.kind == "normal":
            value = NormalDist(self.a, self.b).inv_cdf(min(max(z, 1e-12), 1 - 1e-12))
            return min(max(value, self.low), self.high)
        return self.a

    def describe(self) -> str:
        """Text for the docs: ``uniform 15–25``, ``normal 0.2 ± 0.05 in [0.1, 0.3]``."""
        if self.kind == "uniform":
            return f"uniform {self.a:g}–{self.b:g}"
        if self.kind == "normal":
            bounds = f" in [{self.low:g}, {self.high:g}]" if math.isfinite(self.low) else ""
            return f"normal {self.a:g} ± {self.b:g}{bounds}"
        return f"fixed {self.a:g}"


def _population() -> dict[str, Distribution]:
    return {
        "max_force": Distribution("uniform", 15.0, 25.0),
        "max_torque": Distribution("uniform", 1.0, 2.0),
        "position_gain": Distribution("uniform", 600.0, 1500.0),
        "orientation_gain": Distribution("uniform", 20.0, 60.0),
        "reaction_delay": Distribution("uniform", 0.15, 0.30),
        "muscle_time_constant": Distribution("uniform", 0.04, 0.10),
        "decision_time": Distribution("uniform", 0.25, 0.6),
        "tremor_frequency": Distribution("uniform", 8.5, 11.5),  # its band: within 8-12 Hz
        "tremor_amplitude": Distribution("uniform", 0.1, 0.4),
        "force_noise": Distribution("uniform", 0.05, 0.2),
        "force_noise_fraction": Distribution("uniform", 0.02, 0.08),
        "noise_bandwidth": Distribution("fixed", 2.0),
        "grip_radius": Distribution("fixed", 0.04),
        "overshoot_probability": Distribution("uniform", 0.1, 0.5),
        "overshoot_lapse": Distribution("uniform", 0.15, 0.5),
        "overshoot_radius": Distribution("fixed", 0.03),
        "null_space_force_fraction": Distribution("uniform", 0.7, 1.0),
        "null_space_aim_error_deg": Distribution("uniform", 0.0, 30.0),
        "clearance_margin": Distribution("uniform", 0.01, 0.04),
        "direction_check_time": Distribution("uniform", 0.5, 1.2),
        "patience": Distribution("uniform", 2.0, 6.0),
        "watch_time": Distribution("uniform", 0.3, 0.8),
        "task_variability": Distribution("uniform", 0.05, 0.15),
    }


@dataclass(frozen=True)
class OperatorPopulation:
    """The distribution of every :class:`OperatorParams` field over simulated participants."""

    distributions: Mapping[str, Distribution] = field(default_factory=_population)

    def __post_init__(self) -> None:
        names = {info.name for info in _params.describe(OperatorParams)}
        unknown = sorted(set(self.distributions) - names)
        if unknown:
            raise ParameterError(f"population: unknown parameter {unknown[0]!r}")
        missing = sorted(names - set(self.distributions))
        if missing:
            raise ParameterError(f"population: no distribution for {missing[0]!r}")

    def draw(self, seed: int | np.random.SeedSequence) -> OperatorParams:
        """One participant: a value per field, in field order, from ``seed``.

        Draws are clipped to each field's declared bounds, so a participant is always valid.
        """
        rng = np.random.default_rng(seed)
        values: dict[str, float] = {}
        for info in _params.describe(OperatorParams):
            value = self.distributions[info.name].draw(rng)
            if info.minimum is not None:
                value = max(value, info.minimum)
            if info.maximum is not None:
                value = min(value, info.maximum)
            values[info.name] = value
        return OperatorParams.from_mapping(values)

    def table(self) -> str:
        """The population as a Markdown table (name, unit, nominal, distribution, meaning)."""
        lines = [
            "| parameter | unit | nominal | distribution | meaning |",
            "| --- | --- | --- | --- | --- |",
        ]
        for info in _params.describe(OperatorParams):
            lines.append(
                f"| `{info.name}` | {info.unit} | {info.default:g} | "
                f"{self.distributions[info.name].describe()} | {info.description} |"
            )
        return "\n".join(lines) + "\n"


DEFAULT_POPULATION = OperatorPopulation()
