"""Scenarios as data: initial state, commands, prefilters, duration, step, uncertainty and seed.

The paper scenario of SPEC section 5 ships as ``data/scenarios/paper.toml`` and is the default.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from fahv.config import ConfigError, TomlConfig, check_range
from fahv.vehicle.parameters import AERO_COEFFICIENTS
from fahv.vehicle.uncertainty import UNCERTAINTY_CASES

__all__ = ["InitialState", "Commands", "Prefilters", "Scenario", "paper_scenario", "load_scenario"]


@dataclass(frozen=True)
class InitialState:
    """Initial plant state (SPEC 5): ft/s, ft, rad, rad, rad/s, modal coordinates and rates."""

    V: float = 7846.4
    h: float = 85000.0
    gamma: float = 0.0
    alpha: float = 0.0219
    q: float = 0.0
    eta: tuple[float, float, float, float, float, float] = (0.594, 0.0, -0.0976, 0.0, -0.0335, 0.0)

    def __post_init__(self) -> None:
        check_range("initial_state.V", self.V, 0.0, lo_open=True, unit="ft/s")

    def as_array(self):
        import numpy as np
        return np.array([self.V, self.h, self.gamma, self.alpha, self.q, *self.eta], dtype=float)


@dataclass(frozen=True)
class Commands:
    """Step commands applied through the prefilters at ``t_step`` (SPEC 5: +1000 ft/s, +10000 ft)."""

    V_step: float = 1000.0   # ft/s
    h_step: float = 10000.0  # ft
    t_step: float = 0.0      # s

    def __post_init__(self) -> None:
        check_range("commands.t_step", self.t_step, 0.0, unit="s")


@dataclass(frozen=True)
class Prefilters:
    """Second-order reference prefilters on the V and h commands (SPEC 4.6; values ours).

    A faster velocity prefilter saturates the thrust.
    """

    V_omega: float = 0.03   # rad/s
    V_zeta: float = 0.95
    h_omega: float = 0.03   # rad/s
    h_zeta: float = 0.95

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check_range(f"prefilters.{f.name}", getattr(self, f.name), 0.0, lo_open=True)


@dataclass(frozen=True)
class Scenario(TomlConfig):
    """A closed-loop simulation scenario.

    Attributes
    ----------
    name : str
    duration : float
        Simulated time, s.
    dt : float
        Fixed RK4 step, s (chosen by the step-size convergence study, see the tests).
    output_dt : float
        Spacing of the stored time histories, s (a multiple of ``dt``).
    settle_time : float
        Measures marked "settled" are taken after this time (SPEC 5: 10 s).
    uncertainty : str
        Named case ``nominal``, ``plus30``, ``minus30`` or ``random30``.
    perturbation : dict
        Explicit coefficient errors (name -> d), applied on top of the named case.
    seed : int
        Seeds theta(0), the noise of the realism profile and, for ``random30``, the coefficient
        draw.
    profile : str
        Realism profile: ``ideal`` (the paper's loop), ``realistic`` or a TOML file
        (:mod:`fahv.sim.profiles`).
    profile_overrides : dict
        Entries of the profile replaced for this scenario, in the profile's layout
        (e.g. ``{"sensors": {"h": {"sigma": 0.5}}}``).
    initial_state, commands, prefilters
        See the section classes.
    """

    name: str = "custom"
    description: str = ""
    duration: float = 300.0
    dt: float = 0.005
    output_dt: float = 0.05
    settle_time: float = 10.0
    uncertainty: str = "nominal"
    seed: int = 0
    perturbation: dict = field(default_factory=dict)
    profile: str = "ideal"
    profile_overrides: dict = field(default_factory=dict)
    initial_state: InitialState = field(default_factory=InitialState)
    commands: Commands = field(default_factory=Commands)
    prefilters: Prefilters = field(default_factory=Prefilters)

    def __post_init__(self) -> None:
        check_range("duration", self.duration, 0.0, lo_open=True, unit="s")
        check_range("dt", self.dt, 0.0, 0.05, lo_open=True, unit="s")
        check_range("output_dt", self.output_dt, self.dt, unit="s")
        check_range("settle_time", self.settle_time, 0.0, unit="s")
        if self.uncertainty not in UNCERTAINTY_CASES:
            raise ConfigError(f"key 'uncertainty' = {self.uncertainty!r}; allowed: "
                              f"{list(UNCERTAINTY_CASES)}")
        ratio = self.output_dt / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ConfigError(f"key 'output_dt' = {self.output_dt} must be a whole multiple of "
                              f"dt = {self.dt}")
        if self.seed < 0:
            raise ConfigError(f"key 'seed' = {self.seed} must be >= 0")
        for name, d in self.perturbation.items():
            if name not in AERO_COEFFICIENTS:
                raise ConfigError(f"key 'perturbation.{name}': only the T, D, L, M coefficients may "
                                  f"be perturbed; allowed: {list(AERO_COEFFICIENTS)}")
            vals = d if isinstance(d, (list, tuple)) else [d]
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                raise ConfigError(f"key 'perturbation.{name}' must be a number or a list of numbers"
                                  f" (relative errors), got {d!r}")

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def decimation(self) -> int:
        return int(round(self.output_dt / self.dt))


def paper_scenario(**changes: Any) -> Scenario:
    """The paper's scenario (SPEC 5), optionally with fields changed."""
    ref = resources.files("fahv") / "data" / "scenarios" / "paper.toml"
    with resources.as_file(ref) as p:
        sc = Scenario.from_toml(p)
    return sc.replace(**changes) if changes else sc


def load_scenario(spec: str | Path) -> Scenario:
    """``"paper"`` or a scenario TOML file."""
    if str(spec) == "paper":
        return paper_scenario()
    return Scenario.from_toml(spec)
