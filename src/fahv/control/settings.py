"""Controller settings: gains, robust terms, adaptation, fuzzy premises and filters (SPEC section 4).

The paper's values (SPEC 4.7) are the defaults; every value the paper leaves open is a named field
here with the reason for its value in its comment. Settings are frozen dataclasses loadable from
TOML; three presets ship as data files (``default``, ``full-scaled``, ``paper``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from fahv.config import ConfigError, TomlConfig, check_range

__all__ = [
    "Gains", "RobustTerms", "Adaptation", "FuzzyPremises", "Filters", "ControllerSettings",
    "PRESETS", "controller_preset", "load_controller", "TYPE_REDUCTION_METHODS", "MODES",
]

MODES = ("full", "residual")
TYPE_REDUCTION_METHODS = ("exact", "km", "ekm", "eiasc", "nie-tan", "wu-mendel")
PRESETS = ("default", "full-scaled", "paper", "nominal-backstepping")
#: The presets of SPEC 4.7; ``nominal-backstepping`` is our baseline (adaptation off) for comparison.
PAPER_PRESETS = PRESETS[:3]
CHANNELS = ("V", "gamma", "alpha", "q")


@dataclass(frozen=True)
class Gains:
    """Feedback gains of (27), (35)-(42); all from the paper (SPEC 4.7)."""

    k_o: float = 10.0       # observer output injection, (27)
    k_V: float = 2.0        # velocity loop, (42)
    k_h: float = 2.5        # altitude, (35)
    k_gamma: float = 4.0    # flight-path angle, (36)
    k_alpha: float = 1.0    # angle of attack, (38)
    k_q: float = 40.0       # pitch rate, (40)
    kappa: float = 1.0      # smoothing of the tanh robust terms

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check_range(f"gains.{f.name}", getattr(self, f.name), 0.0, lo_open=True)


@dataclass(frozen=True)
class RobustTerms:
    """Bounds eb_k (the paper's eta-bar_k) of the robust tanh terms and Vbar (ours, SPEC 4.3).

    With these units the robust terms act as small extra gains; Vbar is an upper bound of V over
    the manoeuvre (the paper leaves it open).
    """

    eb_V: float = 1.0         # ft/s^2
    eb_gamma: float = 0.01    # rad/s
    eb_alpha: float = 0.01    # rad/s
    eb_q: float = 0.1         # rad/s^2
    V_bar: float = 10000.0    # ft/s

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            lo_open = f.name == "V_bar"
            check_range(f"robust.{f.name}", getattr(self, f.name), 0.0, lo_open=lo_open)


@dataclass(frozen=True)
class Adaptation:
    """Adaptive laws (37), (39), (41), (43): theta_k' = beta_k e_k phi_k - sigma_k (theta_k - theta0_k).

    ``theta_scale_k`` sets the initial weights, theta_k(0) = theta_scale_k * U[-1, 1] from the run's
    seed (SPEC 4.5: the paper's U[-1, 1] cannot be taken literally in physical units). ``theta_prior_k``
    is the prior theta0_k (a constant for every rule).
    """

    beta_V: float = 1.0
    beta_gamma: float = 1.0
    beta_alpha: float = 1.0
    beta_q: float = 1.0
    sigma_V: float = 0.01
    sigma_gamma: float = 0.1
    sigma_alpha: float = 0.1
    sigma_q: float = 0.1
    theta_scale_V: float = 1.0       # ft/s^2 (ours, residual mode)
    theta_scale_gamma: float = 0.0   # rad/s
    theta_scale_alpha: float = 0.0   # rad/s
    theta_scale_q: float = 0.1       # rad/s^2
    theta_prior_V: float = 0.0
    theta_prior_gamma: float = 0.0
    theta_prior_alpha: float = 0.0
    theta_prior_q: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name.startswith("theta_prior"):
                check_range(f"adaptation.{f.name}", v)
            else:
                check_range(f"adaptation.{f.name}", v, 0.0)


@dataclass(frozen=True)
class FuzzyPremises:
    """Fuzzy sets of the premise variables (ours: the paper does not give them).

    x_V = x_gamma = x_alpha = [V, alpha_hat], x_q = [V, alpha_hat, gamma_hat] (SPEC 4.1). Each input
    has ``n_sets`` interval type-2 Gaussian sets with uncertain standard deviation, centred evenly
    over its range; upper sigma = ``width`` x spacing, lower sigma = ``sigma_ratio`` x upper (the
    names of :func:`fahv.fuzzy.system.grid_system`).
    The ranges cover the manoeuvre with margin (V 7846 -> 8846 ft/s, alpha 0.02-0.03 rad).
    """

    V_range: tuple[float, float] = (7600.0, 9100.0)        # ft/s
    alpha_range: tuple[float, float] = (-0.02, 0.08)       # rad
    gamma_range: tuple[float, float] = (-0.03, 0.03)       # rad
    n_sets: int = 3
    width: float = 0.6
    sigma_ratio: float = 0.7
    type_reduction: str = "exact"

    def __post_init__(self) -> None:
        for name in ("V_range", "alpha_range", "gamma_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ConfigError(f"key 'fuzzy.{name}' = [{lo}, {hi}] must have lower < upper")
        if not 1 <= self.n_sets <= 9:
            raise ConfigError(f"key 'fuzzy.n_sets' = {self.n_sets} is outside the allowed range [1, 9]")
        check_range("fuzzy.width", self.width, 0.0, lo_open=True)
        check_range("fuzzy.sigma_ratio", self.sigma_ratio, 0.0, 1.0, lo_open=True)
        if self.type_reduction not in TYPE_REDUCTION_METHODS:
            raise ConfigError(f"key 'fuzzy.type_reduction' = {self.type_reduction!r}; allowed: "
                              f"{list(TYPE_REDUCTION_METHODS)}")


@dataclass(frozen=True)
class Filters:
    """Command filters and the altitude differentiator (SPEC 4.4, 4.6; values ours).

    The command filters sit above the loop bandwidths but low enough not to saturate the elevator.
    The hdot differentiator must be fast: (36) feeds hdot into alpha_d with a gain ~ k_o/g_gamma ~ 70,
    and a 50 rad/s differentiator destabilises the loop on this model.
    """

    hdot_source: str = "differentiator"   # or "true": hdot = V sin(gamma), as if from an inertial unit
    hdot_omega: float = 100.0             # rad/s
    hdot_zeta: float = 0.9
    gamma_omega: float = 20.0
    gamma_zeta: float = 0.9
    alpha_omega: float = 30.0
    alpha_zeta: float = 0.9
    q_omega: float = 60.0
    q_zeta: float = 0.9

    def __post_init__(self) -> None:
        if self.hdot_source not in ("differentiator", "true"):
            raise ConfigError(f"key 'filters.hdot_source' = {self.hdot_source!r}; allowed: "
                              "['differentiator', 'true']")
        for f in dataclasses.fields(self):
            if f.name != "hdot_source":
                check_range(f"filters.{f.name}", getattr(self, f.name), 0.0, lo_open=True)


@dataclass(frozen=True)
class ControllerSettings(TomlConfig):
    """The complete controller configuration (SPEC section 4).

    Attributes
    ----------
    name : str
        Name shown in reports.
    mode : {"residual", "full"}
        ``full``: F_hat_k = theta_k^T phi_k (the paper as written). ``residual``: F_hat_k = f_k +
        theta_k^T phi_k, the fuzzy part learning only the perturbation (SPEC 4.1).
    quasi_static_bending : bool
        In residual mode, add the nominal eta-terms evaluated at the quasi-static deflection.
    fixed_point_passes : int
        Passes of the joint solution of (40) and (42) (the coupling contracts by ~0.1 per pass).
    gains, robust, adaptation, fuzzy, filters
        See the section classes.
    """

    name: str = "custom"
    description: str = ""
    mode: str = "residual"
    quasi_static_bending: bool = True
    fixed_point_passes: int = 4
    gains: Gains = field(default_factory=Gains)
    robust: RobustTerms = field(default_factory=RobustTerms)
    adaptation: Adaptation = field(default_factory=Adaptation)
    fuzzy: FuzzyPremises = field(default_factory=FuzzyPremises)
    filters: Filters = field(default_factory=Filters)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"key 'mode' = {self.mode!r}; allowed: {list(MODES)}")
        if not 1 <= self.fixed_point_passes <= 50:
            raise ConfigError(f"key 'fixed_point_passes' = {self.fixed_point_passes} is outside the "
                              "allowed range [1, 50]")

    def theta0(self, seed: int, sizes: tuple[int, int, int, int]) -> tuple[np.ndarray, ...]:
        """Initial adaptive weights theta_k(0) = theta_scale_k U[-1, 1] for (V, gamma, alpha, q).

        The draws come from ``numpy.random.default_rng(seed)`` in the fixed order V, gamma, alpha, q
        (each channel draws even when its scale is 0, so changing one scale leaves the others alone).
        """
        rng = np.random.default_rng(seed)
        a = self.adaptation
        scales = (a.theta_scale_V, a.theta_scale_gamma, a.theta_scale_alpha, a.theta_scale_q)
        return tuple(s * rng.uniform(-1.0, 1.0, n) for s, n in zip(scales, sizes))


def controller_preset(name: str) -> ControllerSettings:
    """One of the shipped presets: ``default``, ``full-scaled``, ``paper`` (SPEC 4.7) or the
    baseline ``nominal-backstepping`` (the default preset with the fuzzy adaptation off)."""
    if name not in PRESETS:
        raise ConfigError(f"unknown controller preset {name!r}; allowed: {list(PRESETS)}")
    ref = resources.files("fahv") / "data" / "presets" / f"{name}.toml"
    with resources.as_file(ref) as p:
        return ControllerSettings.from_toml(p)


def load_controller(spec: str | Path) -> ControllerSettings:
    """A preset by name, or settings from a TOML file path."""
    if isinstance(spec, str) and spec in PRESETS:
        return controller_preset(spec)
    path = Path(spec)
    if not path.is_file():
        raise ConfigError(f"controller {str(spec)!r} is neither a preset {list(PRESETS)} nor a file")
    return ControllerSettings.from_toml(path)
