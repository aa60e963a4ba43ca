"""Controller settings: gains, robust terms, adaptation, fuzzy premises and filters.

The paper's values (section VII of the paper) are the defaults; every value the paper leaves open
is a named field here with its unit and the reason for its value in its comment (the same table is
in docs/controller.md, "Every setting"). Settings are frozen dataclasses loadable from TOML; five
presets ship as data files (``default``, ``full-scaled``, ``paper`` and the baselines
``nominal-backstepping`` and ``type1``, docs/compare.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from fahv.config import (ConfigError, TomlConfig, check_choice, check_fields, check_int, check_range,
                         existing_path)

__all__ = [
    "Gains", "RobustTerms", "Adaptation", "FuzzyPremises", "Filters", "ControllerSettings",
    "PRESETS", "controller_preset", "load_controller", "TYPE_REDUCTION_METHODS", "MODES",
]

MODES = ("full", "residual")
TYPE_REDUCTION_METHODS = ("exact", "km", "ekm", "eiasc", "nie-tan", "wu-mendel")
PRESETS = ("default", "full-scaled", "paper", "nominal-backstepping", "type1")
#: The presets that implement the paper; ``nominal-backstepping`` (adaptation off) and ``type1``
#: (the default preset with type-1 sets, ``fuzzy.sigma_ratio = 1``) are our baselines.
PAPER_PRESETS = PRESETS[:3]
CHANNELS = ("V", "gamma", "alpha", "q")
#: Largest feedback gain and robust bound accepted (the paper's largest gain is k_q = 40 1/s).
GAIN_MAX = 1e4


@dataclass(frozen=True)
class Gains:
    """Feedback gains of (27), (35)-(42); all from the paper (section VII)."""

    k_o: float = 10.0       # 1/s; observer output injection (27); paper
    k_V: float = 2.0        # 1/s; velocity loop (42); paper
    k_h: float = 2.5        # 1/s; altitude (35); paper
    k_gamma: float = 4.0    # 1/s; flight-path angle (36); paper
    k_alpha: float = 1.0    # 1/s; angle of attack (38); paper
    k_q: float = 40.0       # 1/s; pitch rate (40); paper
    kappa: float = 1.0      # units of eb_k e_k; smoothing of the tanh robust terms; paper

    def __post_init__(self) -> None:
        check_fields(self, "gains")
        for f in dataclasses.fields(self):
            check_range(f"gains.{f.name}", getattr(self, f.name), 0.0, GAIN_MAX, lo_open=True)


@dataclass(frozen=True)
class RobustTerms:
    """Bounds eb_k (the paper's eta-bar_k) of the robust tanh terms (36), (38), (40), (42) and Vbar.

    The paper gives no values (ours). Each eb_k bounds the fuzzy approximation error of its channel
    in physical units, about ten times the size of F_gamma, F_alpha (~1e-3 rad/s) and a tenth of
    F_q (~1 rad/s^2) and F_V (~10 ft/s^2); with these units the robust terms act as small extra
    gains eb_k^2/kappa. Vbar is an upper bound of V over the manoeuvre.
    """

    eb_V: float = 1.0         # ft/s^2; ~ a tenth of F_V; extra gain eb_V^2/kappa = 1 (ours)
    eb_gamma: float = 0.01    # rad/s; ~10 x F_gamma; extra gain 1e-4, negligible (ours)
    eb_alpha: float = 0.01    # rad/s; ~10 x F_alpha; extra gain 1e-4, negligible (ours)
    eb_q: float = 0.1         # rad/s^2; ~ a tenth of F_q; extra gain 0.01 beside k_q = 40 (ours)
    V_bar: float = 10000.0    # ft/s; upper bound of V (7846 -> 8846 ft/s in the paper's run) (ours)

    def __post_init__(self) -> None:
        check_fields(self, "robust")
        for f in dataclasses.fields(self):
            if f.name == "V_bar":
                check_range("robust.V_bar", self.V_bar, 0.0, 1e5, lo_open=True, unit="ft/s")
            else:
                check_range(f"robust.{f.name}", getattr(self, f.name), 0.0, GAIN_MAX)


@dataclass(frozen=True)
class Adaptation:
    """Adaptive laws (37), (39), (41), (43): theta_k' = beta_k e_k phi_k - sigma_k (theta_k - theta0_k).

    ``theta_scale_k`` sets the initial weights, theta_k(0) = theta_scale_k * U[-1, 1] from the run's
    seed: the paper's U[-1, 1] cannot be taken literally in physical units (docs/controller.md,
    "Adaptive laws"). ``theta_prior_k`` is the prior theta0_k (a constant for every rule).
    beta_k has the unit of (channel unit) / (error unit x s); sigma_k is 1/s.
    """

    beta_V: float = 1.0              # learning rate (43); paper (full-scaled: 100 to learn F_V)
    beta_gamma: float = 1.0          # learning rate (37); paper
    beta_alpha: float = 1.0          # learning rate (39); paper
    beta_q: float = 1.0              # learning rate (41); paper (full-scaled: 1000 to learn F_q)
    sigma_V: float = 0.01            # 1/s; sigma modification (43), keeps theta_V bounded; paper
    sigma_gamma: float = 0.1         # 1/s; sigma modification (37); paper
    sigma_alpha: float = 0.1         # 1/s; sigma modification (39); paper
    sigma_q: float = 0.1             # 1/s; sigma modification (41); paper
    theta_scale_V: float = 1.0       # ft/s^2; theta_V(0) of the order of the residual F_V (ours)
    theta_scale_gamma: float = 0.0   # rad/s; U[-1, 1] rad/s would be ~1000 x F_gamma (ours)
    theta_scale_alpha: float = 0.0   # rad/s; U[-1, 1] rad/s would be ~1000 x F_alpha (ours)
    theta_scale_q: float = 0.1       # rad/s^2; a tenth of F_q ~ 1 rad/s^2 (ours)
    theta_prior_V: float = 0.0       # ft/s^2; the paper's theta'_V, open: leak toward no correction
    theta_prior_gamma: float = 0.0   # rad/s; the paper's theta'_gamma, open: as theta_prior_V
    theta_prior_alpha: float = 0.0   # rad/s; the paper's theta'_alpha, open: as theta_prior_V
    theta_prior_q: float = 0.0       # rad/s^2; the paper's theta'_q, open: as theta_prior_V

    def __post_init__(self) -> None:
        check_fields(self, "adaptation")
        limits = {"beta": (0.0, 1e6), "sigma": (0.0, 1e3), "theta_scale": (0.0, 1e3),
                  "theta_prior": (-1e3, 1e3)}
        for f in dataclasses.fields(self):
            lo, hi = limits[f.name.rsplit("_", 1)[0]]
            check_range(f"adaptation.{f.name}", getattr(self, f.name), lo, hi)


@dataclass(frozen=True)
class FuzzyPremises:
    """Fuzzy sets of the premise variables (ours: the paper does not give them).

    x_V = x_gamma = x_alpha = [V, alpha_hat], x_q = [V, alpha_hat, gamma_hat] (the paper lists
    x_gamma twice; the last is x_q, docs/controller.md). Each input
    has ``n_sets`` interval type-2 Gaussian sets with uncertain standard deviation, centred evenly
    over its range; upper sigma = ``width`` x spacing, lower sigma = ``sigma_ratio`` x upper (the
    names of :func:`fahv.fuzzy.system.grid_system`).
    The ranges cover the manoeuvre with margin (V 7846 -> 8846 ft/s, alpha 0.02-0.03 rad).
    """

    V_range: tuple[float, float] = (7600.0, 9100.0)        # ft/s; 7846 -> 8846 with ~250 margin
    alpha_range: tuple[float, float] = (-0.02, 0.08)       # rad; alpha_hat 0.02-0.03 with margin
    gamma_range: tuple[float, float] = (-0.03, 0.03)       # rad; the climb's gamma_hat, margin
    n_sets: int = 3             # sets per input; enough (9 rules for x_V, 27 for x_q) (ours)
    width: float = 0.6          # upper sigma / spacing; neighbours cross at 0.71 of peak (ours)
    sigma_ratio: float = 0.7    # lower sigma / upper sigma; a 30 % footprint of uncertainty (ours)
    type_reduction: str = "exact"   # exact switch points without iteration (docs/fuzzy.md) (ours)

    def __post_init__(self) -> None:
        check_fields(self, "fuzzy")
        for name, lim, unit in (("V_range", (0.0, 1e5), "ft/s"),
                                ("alpha_range", (-1.6, 1.6), "rad"),
                                ("gamma_range", (-1.6, 1.6), "rad")):
            lo, hi = getattr(self, name)
            for k, v in enumerate((lo, hi)):
                check_range(f"fuzzy.{name}[{k}]", v, *lim, unit=unit)
            if not lo < hi:
                raise ConfigError(f"key 'fuzzy.{name}' = [{lo}, {hi}] must have lower < upper")
        check_int("fuzzy.n_sets", self.n_sets, 1, 9)
        check_range("fuzzy.width", self.width, 0.0, 10.0, lo_open=True)
        check_range("fuzzy.sigma_ratio", self.sigma_ratio, 0.0, 1.0, lo_open=True)
        check_choice("fuzzy.type_reduction", self.type_reduction, TYPE_REDUCTION_METHODS)


@dataclass(frozen=True)
class Filters:
    """Command filters and the altitude differentiator (docs/controller.md, "Filters"; values ours).

    The command filters sit above the loop bandwidths but low enough not to saturate the elevator.
    The hdot differentiator must be fast: (36) feeds hdot into alpha_d with a gain ~ k_o/g_gamma ~ 70,
    and a 50 rad/s differentiator destabilises the loop on this model.
    """

    hdot_source: str = "differentiator"   # or "true": hdot = V sin(gamma), as if from an inertial unit
    hdot_omega: float = 100.0             # rad/s; (36) amplifies hdot ~70 x; 50 rad/s destabilises
    hdot_zeta: float = 0.9                # well damped: no ringing passed on to alpha_d
    gamma_omega: float = 20.0             # rad/s; 5 x above the gamma loop (k_gamma = 4 1/s)
    gamma_zeta: float = 0.9               # well damped: no overshoot in gamma_c
    alpha_omega: float = 30.0             # rad/s; above the gamma filter: inner loop faster
    alpha_zeta: float = 0.9               # well damped: no overshoot in alpha_c
    q_omega: float = 60.0                 # rad/s; above k_q = 40 1/s; faster saturates the elevator
    q_zeta: float = 0.9                   # well damped: no overshoot in q_c

    def __post_init__(self) -> None:
        check_fields(self, "filters")
        check_choice("filters.hdot_source", self.hdot_source, ("differentiator", "true"))
        for f in dataclasses.fields(self):
            if f.name != "hdot_source":
                hi, unit = (1e4, "rad/s") if f.name.endswith("omega") else (10.0, "")
                check_range(f"filters.{f.name}", getattr(self, f.name), 0.0, hi, lo_open=True,
                            unit=unit)


@dataclass(frozen=True)
class ControllerSettings(TomlConfig):
    """The complete controller configuration (docs/controller.md).

    Attributes
    ----------
    name : str
        Name shown in reports.
    mode : {"residual", "full"}
        ``full``: F_hat_k = theta_k^T phi_k (the paper as written). ``residual``: F_hat_k = f_k +
        theta_k^T phi_k, the fuzzy part learning only the perturbation (ours; uses the known
        nominal model, so the paper's unit-free beta_k = 1 suffices).
    description : str
        Free text shown in reports.
    quasi_static_bending : bool
        In residual mode, add the nominal eta-terms evaluated at the quasi-static deflection (ours:
        uses only known data and removes most of the static bending's effect, eta ~ 0.6 at trim;
        off leaves bending to the fuzzy part, as the paper intends).
    fixed_point_passes : int
        Passes of the joint solution of (40) and (42) (the coupling contracts by ~0.1 per pass, so
        4 passes leave ~1e-4 of the first correction).
    gains, robust, adaptation, fuzzy, filters
        See the section classes.
    """

    name: str = "custom"                 # shown in reports
    description: str = ""                # free text shown in reports
    mode: str = "residual"               # knows the nominal model; "full" is the paper as written
    quasi_static_bending: bool = True    # residual mode: nominal eta-terms at the static deflection
    fixed_point_passes: int = 4          # (40)-(42) coupling contracts ~0.1 per pass
    gains: Gains = field(default_factory=Gains)
    robust: RobustTerms = field(default_factory=RobustTerms)
    adaptation: Adaptation = field(default_factory=Adaptation)
    fuzzy: FuzzyPremises = field(default_factory=FuzzyPremises)
    filters: Filters = field(default_factory=Filters)

    def __post_init__(self) -> None:
        check_fields(self)
        check_choice("mode", self.mode, MODES)
        check_int("fixed_point_passes", self.fixed_point_passes, 1, 50)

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
    """One of the shipped presets: ``default``, ``full-scaled``, ``paper`` or the baselines
    ``nominal-backstepping`` (the default preset with the fuzzy adaptation off) and ``type1`` (the
    default preset with type-1 fuzzy sets: ``fuzzy.sigma_ratio = 1``, docs/compare.md).

    Parameters
    ----------
    name : {"default", "full-scaled", "paper", "nominal-backstepping", "type1"}
        The preset (docs/controller.md, "Presets").

    Raises
    ------
    ConfigError
        For an unknown name; the message lists the presets.
    """
    if name not in PRESETS:
        raise ConfigError(f"unknown controller preset {name!r}; allowed: {list(PRESETS)}")
    ref = resources.files("fahv") / "data" / "presets" / f"{name}.toml"
    with resources.as_file(ref) as p:
        return ControllerSettings.from_toml(p)


def load_controller(spec: str | Path) -> ControllerSettings:
    """A preset by name, or settings from a TOML file path.

    Parameters
    ----------
    spec : str or Path
        A preset name (:data:`PRESETS`) or a TOML file.

    Raises
    ------
    ConfigError
        For a name that is neither a preset nor an existing file, and for an invalid file.
    """
    if isinstance(spec, str) and spec in PRESETS:
        return controller_preset(spec)
    if not isinstance(spec, (str, Path)):
        raise ConfigError(f"controller must be a preset name {list(PRESETS)} or a TOML file, got "
                          f"{type(spec).__name__}")
    path = existing_path(spec)
    if path is None:
        from fahv.control.presets import block_preset_names

        blocks = block_preset_names()
        hint = (f"; {str(spec)!r} is a controller-block preset, which simulate, compare and "
                f"montecarlo accept by name" if str(spec) in blocks else
                f" (other controller blocks: {list(blocks)})")
        raise ConfigError(f"controller {str(spec)!r} is neither a preset {list(PRESETS)} nor a "
                          f"file{hint}")
    return ControllerSettings.from_toml(path)
