"""Realism profiles: the sensors, flight computer, actuators and disturbances a run flies with.

A profile is data (``data/profiles/ideal.toml``, ``data/profiles/realistic.toml`` or a user's file):

- ``sensors``: per measured signal (V, h, q, an inertial vertical velocity hdot, and alpha and
  gamma for state-feedback designs) white noise,
  constant bias, first-order lag, transport delay and quantisation (:mod:`fahv.vehicle.sensors`);
- ``flight_computer``: ``continuous`` (the controller integrated with the plant, the paper's
  setting) or ``sampled`` at ``rate`` Hz with zero-order hold and an optional one-sample
  computation delay (:mod:`fahv.sim.loop`);
- ``actuators``: the elevator ideal or second order with a rate limit, the fuel flow ideal or
  first order (:mod:`fahv.vehicle.actuators`); position limits come from the envelope;
- ``gust`` and ``atmosphere``: a vertical gust (1-cosine or Dryden-like) and a density scale on the
  truth model (:mod:`fahv.vehicle.disturbances`).

A scenario names its profile (``profile = "realistic"``) and may override any entry in a
``[profile_overrides]`` table with the same layout (``sensors.h.sigma = 0.5``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from fahv.config import (ConfigError, TomlConfig, check_choice, check_fields, check_range,
                         existing_path, from_mapping, show, to_mapping)
from fahv.vehicle.actuators import ACTUATOR_PARAMETER_NAMES, N_ACTUATOR_PARAMETERS
from fahv.vehicle.disturbances import GUST_KINDS, GUST_PARAMETER_NAMES, N_GUST_PARAMETERS
from fahv.vehicle.sensors import N_SENSOR_PARAMETERS, N_SENSORS, SENSOR_NAMES

__all__ = ["SensorChannel", "DegreeChannel", "RateGyro", "AngleSensor", "Sensors", "FlightComputer", "Elevator", "FuelFlow",
           "Actuators", "Gust", "Atmosphere", "RealismProfile", "PROFILES", "load_profile",
           "profile_preset", "merge_overrides"]

PROFILES = ("ideal", "realistic")
DEG = math.pi / 180.0


@dataclass(frozen=True)
class SensorChannel:
    """One measured signal in its own unit (ft/s for V and hdot, ft for h).

    Attributes
    ----------
    sigma : float
        White-noise standard deviation per sample.
    bias : float
        Constant bias.
    tau : float
        First-order lag time constant, s (0: none).
    delay : float
        Transport delay, s (a whole multiple of the integration step; 0: none).
    quantum : float
        Quantisation step (0: none).
    """

    sigma: float = 0.0
    bias: float = 0.0
    tau: float = 0.0
    delay: float = 0.0
    quantum: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, "sensors")
        for name, hi, unit in (("sigma", 1e4, ""), ("tau", 100.0, "s"), ("delay", 10.0, "s"),
                               ("quantum", 1e4, "")):
            check_range(f"sensors.{name}", getattr(self, name), 0.0, hi, unit=unit)
        check_range("sensors.bias", self.bias, -1e4, 1e4)

    def row(self, scale: float = 1.0) -> tuple[float, float, float, float, float]:
        """(sigma, bias, tau, delay, quantum) in internal units (``scale`` converts the unit)."""
        return (self.sigma * scale, self.bias * scale, self.tau, self.delay, self.quantum * scale)


@dataclass(frozen=True)
class DegreeChannel:
    """A measured angle or angular rate, in degrees (deg/s for a rate) at the edge, rad inside.

    Attributes
    ----------
    sigma_deg : float
        White-noise standard deviation per sample, deg (deg/s).
    bias_deg : float
        Constant bias, deg (deg/s).
    tau : float
        First-order lag, s.
    delay : float
        Transport delay, s.
    quantum_deg : float
        Quantisation step, deg (deg/s).
    """

    sigma_deg: float = 0.0
    bias_deg: float = 0.0
    tau: float = 0.0
    delay: float = 0.0
    quantum_deg: float = 0.0

    _where = "sensors"
    _unit = "deg"

    def __post_init__(self) -> None:
        check_fields(self, self._where)
        for name, hi, unit in (("sigma_deg", 1e3, self._unit), ("tau", 100.0, "s"),
                               ("delay", 10.0, "s"), ("quantum_deg", 1e3, self._unit)):
            check_range(f"{self._where}.{name}", getattr(self, name), 0.0, hi, unit=unit)
        check_range(f"{self._where}.bias_deg", self.bias_deg, -1e3, 1e3, unit=self._unit)

    def row(self, scale: float = 1.0) -> tuple[float, float, float, float, float]:
        """(sigma, bias, tau, delay, quantum) in rad (rad/s)."""
        return (self.sigma_deg * DEG, self.bias_deg * DEG, self.tau, self.delay,
                self.quantum_deg * DEG)


@dataclass(frozen=True)
class RateGyro(DegreeChannel):
    """The pitch-rate channel, in deg/s at the edge (rad/s inside); fields as
    :class:`DegreeChannel`."""

    _where = "sensors.q"
    _unit = "deg/s"


@dataclass(frozen=True)
class AngleSensor(DegreeChannel):
    """A measured flow or flight-path angle (``alpha``, ``gamma``), in deg at the edge (rad
    inside); fields as :class:`DegreeChannel`. Only state-feedback designs read these channels."""

    _where = "sensors.angle"
    _unit = "deg"


@dataclass(frozen=True)
class Sensors:
    """The sensor channels, in the order of :data:`fahv.vehicle.sensors.SENSOR_NAMES`.

    ``hdot`` is an inertial vertical velocity a controller may use; ``alpha`` and ``gamma`` (an
    air-data angle of attack and an inertial flight-path angle) are read only by state-feedback
    designs, which the output-feedback controllers never do.
    """

    V: SensorChannel = field(default_factory=SensorChannel)
    h: SensorChannel = field(default_factory=SensorChannel)
    q: RateGyro = field(default_factory=RateGyro)
    hdot: SensorChannel = field(default_factory=SensorChannel)
    alpha: AngleSensor = field(default_factory=AngleSensor)
    gamma: AngleSensor = field(default_factory=AngleSensor)

    def __post_init__(self) -> None:
        check_fields(self, "sensors")

    def parameter_array(self, dt: float) -> np.ndarray:
        """Rows ``(sigma, bias, tau, delay_steps, quantum)`` per channel, internal units."""
        out = np.zeros((N_SENSORS, N_SENSOR_PARAMETERS))
        for c, name in enumerate(SENSOR_NAMES):
            row = list(getattr(self, name).row())
            row[3] = _whole_steps(f"sensors.{name}.delay", row[3], dt)
            out[c] = row
        return out

    def max_delay_steps(self, dt: float) -> int:
        """The longest transport delay in integration steps."""
        return int(max(self.parameter_array(dt)[:, 3]))


@dataclass(frozen=True)
class FlightComputer:
    """How the controller runs.

    Attributes
    ----------
    mode : {"continuous", "sampled"}
        ``continuous``: integrated with the plant (the paper's setting). ``sampled``: executed at
        ``rate`` with zero-order hold on its commands.
    rate : float
        Sample rate, Hz (sampled mode); ``1/rate`` must be a whole number of integration steps.
    computation_delay : bool
        Apply each sample's commands one sample late (the time to compute them).
    """

    mode: str = "continuous"
    rate: float = 100.0
    computation_delay: bool = False

    def __post_init__(self) -> None:
        check_fields(self, "flight_computer")
        check_choice("flight_computer.mode", self.mode, ("continuous", "sampled"))
        check_range("flight_computer.rate", self.rate, 0.0, 1e5, lo_open=True, unit="Hz")

    def sample_steps(self, dt: float) -> int:
        """Integration steps per sample (1 for a continuous flight computer)."""
        if self.mode == "continuous":
            return 1
        return max(1, _whole_steps("flight_computer.rate (as 1/rate)", 1.0 / self.rate, dt))


@dataclass(frozen=True)
class Elevator:
    """Elevator servo (the canard follows through k_ec).

    Attributes
    ----------
    model : {"ideal", "second-order"}
    bandwidth : float
        Natural frequency omega_n, rad/s.
    damping : float
        Damping ratio zeta.
    rate_limit_deg : float
        Rate limit, deg/s.
    """

    model: str = "ideal"
    bandwidth: float = 50.0
    damping: float = 0.7
    rate_limit_deg: float = 60.0

    def __post_init__(self) -> None:
        check_fields(self, "actuators.elevator")
        check_choice("actuators.elevator.model", self.model, ("ideal", "second-order"))
        check_range("actuators.elevator.bandwidth", self.bandwidth, 0.0, 1e4, lo_open=True,
                    unit="rad/s")
        check_range("actuators.elevator.damping", self.damping, 0.0, 10.0, lo_open=True)
        check_range("actuators.elevator.rate_limit_deg", self.rate_limit_deg, 0.0, 1e5,
                    lo_open=True, unit="deg/s")


@dataclass(frozen=True)
class FuelFlow:
    """Fuel-flow actuator.

    Attributes
    ----------
    model : {"ideal", "first-order"}
    time_constant : float
        Time constant, s.
    """

    model: str = "ideal"
    time_constant: float = 0.1

    def __post_init__(self) -> None:
        check_fields(self, "actuators.fuel")
        check_choice("actuators.fuel.model", self.model, ("ideal", "first-order"))
        check_range("actuators.fuel.time_constant", self.time_constant, 0.0, 100.0, lo_open=True,
                    unit="s")


@dataclass(frozen=True)
class Actuators:
    """Elevator and fuel-flow actuators."""

    elevator: Elevator = field(default_factory=Elevator)
    fuel: FuelFlow = field(default_factory=FuelFlow)

    def __post_init__(self) -> None:
        check_fields(self, "actuators")

    def parameter_array(self, phi_limits, delta_e_limits) -> np.ndarray:
        """The actuator block's parameters (:data:`ACTUATOR_PARAMETER_NAMES`)."""
        e, f = self.elevator, self.fuel
        values = {"de_dynamic": float(e.model != "ideal"), "de_omega": e.bandwidth,
                  "de_zeta": e.damping, "de_rate_max": e.rate_limit_deg * DEG,
                  "de_min": delta_e_limits[0], "de_max": delta_e_limits[1],
                  "phi_dynamic": float(f.model != "ideal"), "phi_tau": f.time_constant,
                  "phi_min": phi_limits[0], "phi_max": phi_limits[1]}
        assert len(values) == N_ACTUATOR_PARAMETERS
        return np.array([values[n] for n in ACTUATOR_PARAMETER_NAMES])

    def eigenvalues(self) -> list[complex]:
        """Poles of the dynamic actuators, 1/s (for the step-size check)."""
        out: list[complex] = []
        if self.elevator.model != "ideal":
            w, z = self.elevator.bandwidth, self.elevator.damping
            out.extend(np.roots([1.0, 2.0 * z * w, w * w]).tolist())
        if self.fuel.model != "ideal":
            out.append(-1.0 / self.fuel.time_constant)
        return out


@dataclass(frozen=True)
class Gust:
    """Vertical gust, entering as an angle-of-attack disturbance w_g/V.

    Attributes
    ----------
    kind : {"none", "one-minus-cosine", "dryden"}
    amplitude : float
        Peak vertical velocity of the 1-cosine gust, ft/s (positive up).
    t_start : float
        Start of the 1-cosine gust, s.
    duration : float
        Length of the 1-cosine gust, s.
    sigma : float
        Standard deviation of the Dryden-like turbulence, ft/s.
    scale_length : float
        Turbulence scale length L_w, ft.
    """

    kind: str = "none"
    amplitude: float = 0.0
    t_start: float = 0.0
    duration: float = 1.0
    sigma: float = 0.0
    scale_length: float = 1750.0

    def __post_init__(self) -> None:
        check_fields(self, "gust")
        check_choice("gust.kind", self.kind, GUST_KINDS)
        check_range("gust.amplitude", self.amplitude, -1e3, 1e3, unit="ft/s")
        check_range("gust.t_start", self.t_start, 0.0, 1e5, unit="s")
        check_range("gust.duration", self.duration, 0.0, 1e5, lo_open=True, unit="s")
        check_range("gust.sigma", self.sigma, 0.0, 1e3, unit="ft/s")
        check_range("gust.scale_length", self.scale_length, 0.0, 1e6, lo_open=True, unit="ft")

    def parameter_array(self) -> np.ndarray:
        """The gust block's parameters (:data:`GUST_PARAMETER_NAMES`)."""
        values = {"kind": float(GUST_KINDS.index(self.kind)), "amplitude": self.amplitude,
                  "t_start": self.t_start, "duration": self.duration, "sigma": self.sigma,
                  "scale_length": self.scale_length}
        assert len(values) == N_GUST_PARAMETERS
        return np.array([values[n] for n in GUST_PARAMETER_NAMES])


@dataclass(frozen=True)
class Atmosphere:
    """Atmosphere error of the truth model.

    Attributes
    ----------
    density_scale : float
        The truth model's density is this times the nominal (1: no error).
    """

    density_scale: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self, "atmosphere")
        check_range("atmosphere.density_scale", self.density_scale, 0.0, 10.0, lo_open=True)


@dataclass(frozen=True)
class RealismProfile(TomlConfig):
    """Sensors, flight computer, actuators and disturbances of a run (module docstring).

    Attributes
    ----------
    name : str
    description : str
    sensors, flight_computer, actuators, gust, atmosphere
        See the section classes.
    """

    name: str = "ideal"
    description: str = ""
    sensors: Sensors = field(default_factory=Sensors)
    flight_computer: FlightComputer = field(default_factory=FlightComputer)
    actuators: Actuators = field(default_factory=Actuators)
    gust: Gust = field(default_factory=Gust)
    atmosphere: Atmosphere = field(default_factory=Atmosphere)

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def is_ideal(self) -> bool:
        """True for exact continuous measurements, a continuous controller and instant actuators."""
        return (self.flight_computer.mode == "continuous" and self.sensors == Sensors()
                and self.actuators.elevator.model == "ideal"
                and self.actuators.fuel.model == "ideal" and self.gust.kind == "none"
                and self.atmosphere.density_scale == 1.0)

    def with_overrides(self, overrides: Mapping[str, Any] | None) -> "RealismProfile":
        """A copy with entries replaced by a nested mapping of the profile's layout."""
        if not overrides:
            return self
        if not isinstance(overrides, Mapping):
            raise ConfigError(f"key 'profile_overrides' must be a table, got {show(overrides)}")
        data = merge_overrides(to_mapping(self), overrides, where="profile_overrides")
        return from_mapping(RealismProfile, data)


def _whole_steps(key: str, seconds: float, dt: float) -> int:
    """``seconds`` as a whole number of integration steps ``dt``, or a ConfigError."""
    n = seconds / dt
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise ConfigError(f"key '{key}' = {seconds} s must be a whole multiple of the integration "
                          f"step dt = {dt} s")
    return int(round(n))


def merge_overrides(base: Mapping[str, Any], overrides: Mapping[str, Any], *,
                    where: str) -> dict[str, Any]:
    """``base`` with the entries of the nested mapping ``overrides`` replaced; unknown keys refused."""
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"key '{where}' must be a table, got {show(overrides)}")
    out = dict(base)
    for k, v in overrides.items():
        if k not in out:
            raise ConfigError(f"unknown key '{where}.{k}'; allowed: {sorted(out)}")
        if isinstance(out[k], Mapping):
            if not isinstance(v, Mapping):
                raise ConfigError(f"key '{where}.{k}' must be a table, got {v!r}")
            out[k] = merge_overrides(out[k], v, where=f"{where}.{k}")
        else:
            out[k] = v
    return out


def profile_preset(name: str) -> RealismProfile:
    """A shipped profile: ``ideal`` or ``realistic``."""
    if name not in PROFILES:
        raise ConfigError(f"unknown realism profile {name!r}; allowed: {list(PROFILES)} or a "
                          "TOML file")
    ref = resources.files("fahv") / "data" / "profiles" / f"{name}.toml"
    with resources.as_file(ref) as p:
        return RealismProfile.from_toml(p)


def load_profile(spec: "str | Path | RealismProfile | None") -> RealismProfile:
    """A profile by name (``ideal``, ``realistic``), from a TOML file, or as given."""
    if spec is None:
        return profile_preset("ideal")
    if isinstance(spec, RealismProfile):
        return spec
    if isinstance(spec, str) and spec in PROFILES:
        return profile_preset(spec)
    if not isinstance(spec, (str, Path)):
        raise ConfigError(f"realism profile must be a name {list(PROFILES)}, a TOML file or a "
                          f"RealismProfile, got {type(spec).__name__}")
    path = existing_path(spec)
    if path is None:
        raise ConfigError(f"realism profile {str(spec)!r} is neither a shipped profile "
                          f"{list(PROFILES)} nor a file")
    return RealismProfile.from_toml(path)
