"""Settings of the ``robust`` controller (ours, not the paper's), frozen dataclasses from TOML.

The ``robust`` controller (:mod:`fahv.control.robust`) keeps the paper's architecture -- an
observer, backstepping on h -> gamma -> alpha -> q, the velocity law (42), IT2 fuzzy approximators
with adaptive consequents -- and changes what made the paper's design fragile (docs/robust.md).
Every field is ours; its unit and the reason for its value are in the comment beside it, in
``data/presets/robust.toml`` and in docs/robust.md, "Every setting".
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from fahv.config import ConfigError, TomlConfig, check_choice, check_int, check_range

__all__ = ["RobustGains", "RobustObserver", "ExactAltitude", "RobustAdaptation", "RobustFuzzy",
           "CommandFilters", "Protection", "PitchNotch", "Governor", "RobustSettings",
           "load_robust", "ROBUST_PRESETS", "VERTICAL_VELOCITY_CHECK_SPEED"]

#: Speed (ft/s) at which the first vertical-velocity gain (R3b) is checked: above the fastest
#: manoeuvre (library 7346-9346 ft/s), as the fuzzy premises' V range.
VERTICAL_VELOCITY_CHECK_SPEED = 10000.0
#: The shipped settings files of the robust controller (``data/presets/<name>.toml``).
ROBUST_PRESETS = ("robust", "robust-ins")
TYPE_REDUCTION_METHODS = ("exact", "km", "ekm", "eiasc", "nie-tan", "wu-mendel")


def _check_fields(section: str, obj, *, nonnegative: tuple[str, ...] = (),
                  free: tuple[str, ...] = ()) -> None:
    """Every number of ``obj`` finite and > 0, those in ``nonnegative`` >= 0, ``free`` unbounded."""
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        if f.name in free:
            check_range(f"{section}.{f.name}", float(v))
        else:
            check_range(f"{section}.{f.name}", float(v), 0.0, lo_open=f.name not in nonnegative)


@dataclass(frozen=True)
class RobustGains:
    """Backstepping gains (35)-(42), the robust tanh terms and the altitude gain factor (R10).

    The loops are separated in time scale, q > alpha > gamma > h, with the pitch loop inside what a
    100 Hz computer with a one-sample delay, a 50 rad/s elevator servo and a 60 deg/s rate limit
    carry (docs/robust.md, "Gains").
    """

    k_h: float = 0.55       # 1/s; altitude (35): > 1/2 (Theorem 1); h noise grows with k_h k_gamma
    k_gamma: float = 1.8    # 1/s; flight-path angle (36): about half the alpha loop
    k_alpha: float = 3.0    # 1/s; angle of attack (38): the pitch loop's low-frequency gain
    k_q: float = 14.0       # 1/s; pitch rate (40): ~11 rad/s crossover with 43 ms delay and lag
    k_V: float = 8.0        # 1/s; velocity (42): initial thrust/drag errors stay within 2 ft/s
    kappa: float = 1.0      # units of eb e; tanh smoothing of the V and q robust terms (paper)
    eb_V: float = 0.3       # ft/s^2; bound of the V approximation error, tanh term of (42)
    eb_gamma: float = 0.0   # rad/s; fixed part of the bound in (36); the observer adds its own
    eb_alpha: float = 0.0   # rad/s; fixed part of the bound in (38)
    n_sigma: float = 3.0    # the bounds of (36), (38) add n_sigma x the lift residual's 1-sigma
    kappa_gamma: float = 1.5e-5   # rad^2/s; extra gain eb^2/kappa ~ 5 1/s at engagement (36)
    kappa_alpha: float = 1.5e-5   # rad^2/s; the same in (38)
    eb_q: float = 0.05      # rad/s^2; bound of the q approximation error, tanh term of (40)
    V_bar: float = 10000.0  # ft/s; upper bound of V, scales the e_h cross term of (36) (paper)
    altitude_error_scale: float = 3.0   # ft; k_h x (1 + (e_h/scale)^2) above the noise (R10)
    altitude_gain_max: float = 3.0      # the most that factor reaches
    altitude_error_large: float = 8.0   # ft; beyond it the correction k_h f e_h stops growing
    altitude_gain_large: float = 1.5    # ... until the factor has fallen to this (R10)

    def __post_init__(self) -> None:
        _check_fields("gains", self, nonnegative=("eb_V", "eb_gamma", "eb_alpha", "eb_q",
                                                  "altitude_error_large"))
        check_range("gains.altitude_gain_max", self.altitude_gain_max, 1.0)
        check_range("gains.altitude_gain_large", self.altitude_gain_large, 1.0)


@dataclass(frozen=True)
class RobustObserver:
    """Observers: the altitude Kalman-Bucy filter (R2)-(R3), the pitch-rate predictor (R12) and the
    velocity estimate (R13).

    The altitude filter estimates h, gamma, alpha, the lift residual, the lift-slope error and the
    gyro bias from the altitude innovation h - h_hat (h is never differentiated). Its covariance
    starts at the uncertainty of the engagement, so it is fast while it learns and settles to the
    noise-optimal bandwidth. The noise intensities are design values of a sensor set like the
    ``realistic`` profile; the controller never reads the measurements' statistics, only, for
    :class:`ExactAltitude`, whether its altitude sensor is specified exact.
    """

    altitude_noise: float = 1.0       # ft per sample: GPS/INS blended altitude (design value)
    sample_time: float = 0.01         # s: the sample of that noise (100 Hz)
    gyro_noise_deg: float = 0.01      # deg/s per sample: tactical-grade rate gyro
    lift_walk: float = 5e-6           # rad/s per sqrt(s): slow drift; faster passes h noise to q
    bias_walk_deg: float = 1e-5       # deg/s per sqrt(s): the gyro bias is nearly constant
    initial_altitude: float = 0.6     # ft: 1-sigma of h_hat(0); < 1 ft: (R3) stable at 50 Hz
    initial_gamma_deg: float = 0.01   # deg: the flight starts level
    initial_alpha_deg: float = 0.05   # deg: alpha_hat(0) is the nominal trim
    initial_lift: float = 2e-3        # rad/s: 1-sigma at engagement; random30 starts: 1e-3
    initial_bias_deg: float = 0.01    # deg/s: twice the gyro-bias class of the realistic profile
    bias_bound_deg: float = 0.007     # deg/s: projection bound of b_hat, 1.4 x the gyro's class
    initial_lift_slope: float = 0.3   # 1-sigma of the lift-slope error: the 30 % class
    lift_slope_walk: float = 1e-3     # fraction per sqrt(s): the slope error is a constant
    lift_slope_bound: float = 0.6     # projection bound, fraction: twice the 30 % uncertainty
    estimate_lift_slope: bool = True  # adaptive lift slope in the observer and the laws
    estimate_bias: bool = True        # estimate the rate-gyro bias (a biased gyro drifts alpha)
    pitch_rate_gain: float = 10.0     # 1/s: injection l_q of the pitch-rate predictor (R12)
    pitch_rate_engagement: float = 2.0   # x l_q while the lift is learnt: trim moment found (R12a)
    elevator_bandwidth: float = 30.0  # rad/s: servo and delay as one lag in the predictor
    velocity_gain: float = 10.0       # 1/s: injection l_V of the velocity predictor (R13)
    velocity_engagement: float = 2.0  # x l_V while the lift is learnt: start drag found (R12a)
    fuel_time_constant: float = 0.1   # s: fuel valve and feed line as one lag in the predictor
    pitch_rate_boost: float = 4.0     # x the (R12a) gains at t = 0, fading to 1 by boost_time
    boost_time: float = 0.3           # s: before the elevator has moved far from the trim (R12b)
    elevator_rate_limit_deg: float = 60.0   # deg/s: the surface's rate limit in the servo model
    consistency_time: float = 0.5     # s: averaging time of the innovation test (R3a)
    consistency_threshold: float = 3.0   # sigmas of the averaged innovation before the walk grows
    inflation_walk: float = 5e-5      # rad/s per sqrt(s): lift walk added per unit excess (R3a)
    inflation_max: float = 4.0        # the most the excess reaches: the added walk at most 2 x
    vertical_velocity: bool = False   # fuse an inertial vertical velocity (the hdot sensor) (R2b)
    vertical_velocity_noise: float = 1.0   # ft/s per sample: its design noise, 10 x an INS (R3b)
    moment_feedforward: bool = False  # predictor's l_q e in (40), (R4b): unlearnt moment (R12d)

    def vertical_velocity_rate(self, V: float) -> float:
        """The first gain of the vertical-velocity innovation (1/s) at speed ``V`` (ft/s):
        (V sigma_gamma(0)/vertical_velocity_noise)^2/sample_time (R3b)."""
        sd = V * math.radians(self.initial_gamma_deg) / self.vertical_velocity_noise
        return sd * sd / self.sample_time

    def __post_init__(self) -> None:
        _check_fields("observer", self, nonnegative=("inflation_walk",))
        for key in ("pitch_rate_engagement", "velocity_engagement", "pitch_rate_boost"):
            check_range(f"observer.{key}", getattr(self, key), 1.0)
        rate = (self.initial_altitude / self.altitude_noise) ** 2 / self.sample_time
        # the covariance (R3) starts decaying at 2 x rate: RK4 at a 50 Hz flight computer is
        # stable while 2 x rate x 0.02 s < 2.8
        if rate > 70.0:
            raise ConfigError(f"keys 'observer.initial_altitude' = {self.initial_altitude} and "
                              f"'observer.altitude_noise' = {self.altitude_noise}: the first "
                              f"innovation gain {rate:.0f} 1/s exceeds 70 1/s (RK4 of the "
                              "covariance at 50 Hz); allowed: (initial_altitude/altitude_noise)^2"
                              "/sample_time <= 70")
        if self.vertical_velocity:
            rate = self.vertical_velocity_rate(VERTICAL_VELOCITY_CHECK_SPEED)
            if rate > 70.0:
                raise ConfigError(
                    f"keys 'observer.initial_gamma_deg' = {self.initial_gamma_deg} and "
                    f"'observer.vertical_velocity_noise' = {self.vertical_velocity_noise}: the "
                    f"first vertical-velocity gain {rate:.0f} 1/s at "
                    f"{VERTICAL_VELOCITY_CHECK_SPEED:.0f} ft/s exceeds 70 1/s (RK4 of the "
                    f"covariance at 50 Hz); allowed: ({VERTICAL_VELOCITY_CHECK_SPEED:.0f} ft/s x "
                    "initial_gamma (rad)/vertical_velocity_noise)^2/sample_time <= 70")


@dataclass(frozen=True)
class ExactAltitude:
    """The altitude filter designed for an exact altitude sensor (R3c).

    A Kalman filter is tuned to its sensor's specification. The ``observer`` values are designed
    for the 1 ft class of a GPS/INS altitude. When ``enabled`` and the run's altitude sensor is
    specified with neither noise nor quantisation (``sensors.h.sigma`` and ``quantum`` 0, as in
    the ``ideal`` profile), these three values replace the observer's: a design noise standing
    for the model error alone, so the lift residual is learnt faster, and a wider lift-slope
    prior. The first innovation gain (initial_altitude / altitude_noise)^2 / sample_time stays
    that of the noisy design. A noisy altitude keeps the ``observer`` values exactly.
    """

    enabled: bool = True
    altitude_noise: float = 0.25      # ft per sample: the model error of an exact h, as noise
    initial_altitude: float = 0.15    # ft: keeps the noisy design's first innovation gain, 36 1/s
    initial_lift_slope: float = 0.5   # 1-sigma of the lift-slope error at engagement, fraction

    def __post_init__(self) -> None:
        _check_fields("exact_altitude", self)

    def applies_to(self, sensor) -> bool:
        """True when enabled and ``sensor`` (a profile's ``sensors.h``) has neither noise nor
        quantisation."""
        return self.enabled and sensor.sigma == 0.0 and sensor.quantum == 0.0

    def observer_for(self, observer: RobustObserver) -> RobustObserver:
        """``observer`` with the exact-altitude values (validated as every observer)."""
        return dataclasses.replace(observer, altitude_noise=self.altitude_noise,
                                   initial_altitude=self.initial_altitude,
                                   initial_lift_slope=self.initial_lift_slope)


@dataclass(frozen=True)
class RobustAdaptation:
    """Adaptive laws with normalized regressors, projection onto boxes and dead-zones (R7)-(R8).

    theta_k' = Proj(beta_k dz(e_k) phi_k/(phi_k^T phi_k) - sigma_k theta_k): with the normalized
    regressor F_hat_k' = beta_k dz(e_k), so beta_k is an integral gain in the channel's own units.
    The velocity residual and the thrust effectiveness learn from the velocity prediction error
    (R13), the moment residual from the pitch-rate prediction error (R12), the lift residual from
    the altitude innovation with the observer's gain.
    """

    beta_V: float = 25.0          # (ft/s^2)/(ft/s)/s; l_V^2/4: the V predictor critically damped
    beta_q: float = 25.0          # (rad/s^2)/(rad/s)/s; l_q^2/4: the predictor critically damped
    sigma_V: float = 0.001        # 1/s; leak toward 0, slow beside the loop (1000 s)
    sigma_gamma: float = 0.001    # 1/s; leak of the lift residual
    sigma_q: float = 0.001        # 1/s; leak of the moment residual
    dead_zone_V: float = 0.05     # ft/s; half the V sensor's noise: below it, no learning
    dead_zone_q: float = 2e-4     # rad/s; about the gyro's noise (0.01 deg/s)
    bound_V: float = 40.0         # ft/s^2; |F_V residual| <= 30 % of thrust (~60) + drag (~30)
    bound_gamma: float = 0.004    # rad/s; |lift residual| <= the lift's g/V (4e-3) at Mach 8
    bound_q: float = 3.0          # rad/s^2; |moment residual| <= 30 % of each CM term, ~1 rad/s^2
    thrust_effectiveness: bool = True   # also adapt c_hat in g_V (1 + c_hat)
    bound_thrust: float = 0.6     # |c_hat|: twice the 30 % uncertainty of the thrust polynomial
    elevator_effectiveness: bool = True  # also adapt c_q in g_q (1 + c_q) (R12c)
    bound_elevator: float = 0.35  # |c_q|: the 30 % of CM_de + k_ec CM_dc and a margin
    elevator_scale_deg: float = 10.0  # deg; regressor (delta_e - delta_e_0)/scale of c_q
    elevator_boost: bool = False  # c_q learns with the (R12b) boost too: off, a pitch-loop gain
    elevator_average_time: float = 5.0  # s; the deflection's recent average, for the gate below
    elevator_move_deg: float = 1.0  # deg from that average for full c_q learning; 0: always

    def __post_init__(self) -> None:
        _check_fields("adaptation", self, nonnegative=("beta_V", "beta_q", "sigma_V", "sigma_gamma",
                                                        "sigma_q", "dead_zone_V", "dead_zone_q",
                                                        "elevator_move_deg"))


@dataclass(frozen=True)
class RobustFuzzy:
    """IT2 fuzzy premises x_V = x_gamma = [V, alpha_hat], x_q = [V, alpha_hat, gamma_hat] (18).

    The ranges cover the manoeuvre library (V 7346-9346 ft/s, alpha 0.5-3.5 deg, |gamma| < 3 deg)
    with margin.
    """

    V_range: tuple[float, float] = (7000.0, 10000.0)   # ft/s; library 7346-9346 ft/s + margin
    alpha_range: tuple[float, float] = (-0.02, 0.08)   # rad; -1.1 to 4.6 deg
    gamma_range: tuple[float, float] = (-0.05, 0.05)   # rad; +-2.9 deg
    n_sets: int = 3              # sets per input: 9 rules for x_V, 27 for x_q
    width: float = 0.6           # upper sigma / spacing
    sigma_ratio: float = 0.7     # lower sigma / upper sigma: a 30 % footprint of uncertainty
    type_reduction: str = "exact"   # exact switch points (docs/fuzzy.md)

    def __post_init__(self) -> None:
        for name in ("V_range", "alpha_range", "gamma_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ConfigError(f"key 'fuzzy.{name}' = [{lo}, {hi}] must have lower < upper")
        check_int("fuzzy.n_sets", self.n_sets, 1, 9)
        check_range("fuzzy.width", self.width, 0.0, lo_open=True)
        check_range("fuzzy.sigma_ratio", self.sigma_ratio, 0.0, 1.0, lo_open=True)
        check_choice("fuzzy.type_reduction", self.type_reduction, TYPE_REDUCTION_METHODS)


@dataclass(frozen=True)
class CommandFilters:
    """Second-order command filters of the virtual controls (R4) (omega_n rad/s, zeta).

    Their derivatives feed the next step forward, so they also set how much altitude noise
    reaches the elevator: they sit just above the loop they serve.
    """

    gamma_omega: float = 5.0    # rad/s; the feedback part of gamma_d only (the reference exact)
    gamma_zeta: float = 0.9     # well damped
    alpha_omega: float = 9.0    # rad/s; alpha_d at engagement, while the lift is learnt (R4a)
    alpha_zeta: float = 0.9     # well damped
    alpha_omega_settled: float = 4.0   # rad/s; once learnt: h noise reaches q via alphadot_c
    alpha_sd_ref: float = 3e-4  # rad/s; lift-residual 1-sigma below which the filter slows (R4a)
    q_omega: float = 40.0       # rad/s; ~3 x k_q, below the second bending mode (54 rad/s)
    q_zeta: float = 0.9         # well damped

    def __post_init__(self) -> None:
        _check_fields("filters", self)
        if self.alpha_omega_settled > self.alpha_omega:
            raise ConfigError(f"key 'filters.alpha_omega_settled' = {self.alpha_omega_settled} "
                              f"must not exceed 'alpha_omega' = {self.alpha_omega}")


@dataclass(frozen=True)
class Protection:
    """Magnitude and rate limits of the command filters (R4): flight-path, alpha and q protection.

    They do not bind in the paper's manoeuvre; the rate limits keep early, noisy estimates from
    swinging the pitch commands faster than the elevator can follow.
    """

    gamma_max_deg: float = 5.0        # deg; |gamma_c|: twice the 0.1 rad/s climb's 2.6 deg
    gamma_rate_max_deg: float = 2.0   # deg/s; |gammadot_c|
    alpha_min_deg: float = -1.0       # deg; alpha_c >= -1 (envelope -5 deg: margin for overshoot)
    alpha_max_deg: float = 6.0        # deg; alpha_c <= 6 (envelope 10 deg: margin for overshoot)
    alpha_rate_max_deg: float = 3.0   # deg/s; |alphadot_c|: a 1 deg correction takes ~0.3 s
    q_max_deg: float = 6.0            # deg/s; |q_c|
    q_rate_max_deg: float = 20.0      # deg/s^2; |qdot_c|: elevator demands within 60 deg/s
    trim_protection: bool = True      # alpha_c within the range the elevator can trim (R4b)
    trim_margin_deg: float = 3.0      # deg of elevator kept from the limits for the pitch loop
    fuel_protection: bool = True      # thrust cut when the law asks for more elevator (R4c)
    fuel_margin_deg: float = 1.0      # deg of elevator kept from the limits by (R4c)

    def __post_init__(self) -> None:
        _check_fields("protection", self, free=("alpha_min_deg",),
                      nonnegative=("trim_margin_deg", "fuel_margin_deg"))
        if not self.alpha_min_deg < self.alpha_max_deg:
            raise ConfigError(f"key 'protection.alpha_min_deg' = {self.alpha_min_deg} must be "
                              f"below 'alpha_max_deg' = {self.alpha_max_deg}")


@dataclass(frozen=True)
class PitchNotch:
    """Notch on the measured pitch rate at the first bending mode (R1).

    N(s) = (s^2 + 2 zeta_num w s + w^2)/(s^2 + 2 zeta_den w s + w^2): depth zeta_num/zeta_den at
    w, unit gain at DC (the observer's attitude integral is unchanged). The mode sits at
    21.2-21.6 rad/s over the library (it does not move with the aerodynamic uncertainty).
    """

    enabled: bool = True     # keep the first bending mode out of the pitch loop
    omega: float = 21.35     # rad/s; the first bending mode of the trimmed vehicle
    zeta_num: float = 0.02   # the mode's own damping: the notch's zero sits on it
    zeta_den: float = 0.04   # narrow: half the gain at w, ~6 deg of phase lag at 11 rad/s

    def __post_init__(self) -> None:
        _check_fields("notch", self)
        if not self.zeta_num < self.zeta_den:
            raise ConfigError(f"key 'notch.zeta_num' = {self.zeta_num} must be below 'zeta_den' = "
                              f"{self.zeta_den} (a notch, not a peak)")


@dataclass(frozen=True)
class Governor:
    """Reference governor (R6): V and h references followed within what the vehicle can do.

    Each axis is a second-order follower of the reference with its acceleration and rate bounded;
    transparent when no bound binds; a lag of more than 4 zeta^2 catch_up/omega^2 closes on a
    braking curve (R6b, ``braking``). The velocity bounds are model-based: Vdot within
    F_hat_V + g_V (1 + c_hat) phi for phi between the fuel limits less ``phi_margin``.
    """

    enabled: bool = True       # follow the reference within the vehicle's capability
    omega: float = 0.15        # rad/s; catch-up after a bound released, 5 x the 0.03 prefilter
    zeta: float = 1.0          # no overshoot when catching up
    hdot_max: float = 600.0    # ft/s; climb/descent rate (~4.4 deg of flight path at 7800 ft/s)
    hddot_max: float = 33.0    # ft/s^2; ~1 g: more loses the +-30 % cases at 0.1 rad/s prefilters
    rate_tau: float = 2.0      # s; how softly a rate bound is approached
    phi_margin: float = 0.03   # fuel-ratio headroom for the velocity feedback
    catch_up_h: float = 6.0    # ft/s^2; catch-up of a lagging h_g (0.2 g); half brakes (R6b)
    catch_up_V: float = 5.0    # ft/s^2; catch-up acceleration of a lagging V_g
    trim_bound: bool = True    # h acceleration within what the trimmable alpha range gives (R6a)
    braking: bool = True       # a long catch-up closes on a braking curve: it stops (R6b)

    def __post_init__(self) -> None:
        _check_fields("governor", self)


@dataclass(frozen=True)
class RobustSettings(TomlConfig):
    """The complete configuration of the robust controller (ours; docs/robust.md).

    Attributes
    ----------
    name, description : str
        Shown in reports.
    quasi_static_bending : bool
        Nominal eta-terms at the quasi-static deflection in the known model (as ``default``).
    fixed_point_passes : int
        Passes of the elevator and fuel laws (the thrust terms are at the fuel flow of the
        predictor, the drag at the new elevator: one pass is exact unless the quasi-static
        bending depends on the elevator).
    gains, observer, exact_altitude, adaptation, fuzzy, filters, protection, notch, governor
        See the section classes.
    """

    name: str = "robust"
    description: str = ""
    quasi_static_bending: bool = True
    fixed_point_passes: int = 2
    gains: RobustGains = field(default_factory=RobustGains)
    observer: RobustObserver = field(default_factory=RobustObserver)
    exact_altitude: ExactAltitude = field(default_factory=ExactAltitude)
    adaptation: RobustAdaptation = field(default_factory=RobustAdaptation)
    fuzzy: RobustFuzzy = field(default_factory=RobustFuzzy)
    filters: CommandFilters = field(default_factory=CommandFilters)
    protection: Protection = field(default_factory=Protection)
    notch: PitchNotch = field(default_factory=PitchNotch)
    governor: Governor = field(default_factory=Governor)

    def __post_init__(self) -> None:
        check_int("fixed_point_passes", self.fixed_point_passes, 1, 20)
        try:    # the exact-altitude observer is checked when loaded, not when first flown
            self.exact_altitude.observer_for(self.observer)
        except ConfigError as exc:
            raise ConfigError(f"[exact_altitude] with [observer]: {exc}".replace(
                "'observer.initial_altitude'", "'exact_altitude.initial_altitude'").replace(
                "'observer.altitude_noise'", "'exact_altitude.altitude_noise'")) from None

    def exact_altitude_settings(self) -> RobustSettings:
        """These settings with the exact-altitude observer (R3c) in place of the observer's."""
        return dataclasses.replace(self, observer=self.exact_altitude.observer_for(self.observer))


def load_robust(spec: str | Path = "robust") -> RobustSettings:
    """A shipped robust preset by name (:data:`ROBUST_PRESETS`) or settings from a TOML file.

    Parameters
    ----------
    spec : str or path
        Preset name or file.

    Returns
    -------
    RobustSettings

    Raises
    ------
    ConfigError
        Neither a preset nor a readable, valid settings file.
    """
    if isinstance(spec, str) and spec in ROBUST_PRESETS:
        ref = resources.files("fahv") / "data" / "presets" / f"{spec}.toml"
        with resources.as_file(ref) as p:
            return RobustSettings.from_toml(p)
    path = Path(spec)
    if not path.is_file():
        raise ConfigError(f"robust controller {str(spec)!r} is neither a preset "
                          f"{list(ROBUST_PRESETS)} nor a file")
    return RobustSettings.from_toml(path)
