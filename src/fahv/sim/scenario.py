"""Scenarios as data: initial state, commands, prefilters, duration, step, uncertainty and seed.

The paper scenario (the paper's simulation study, docs/simulation.md) ships as
``data/scenarios/paper.toml`` and is the default.

Every value is checked where the scenario is made (from a file, from Python or by
:meth:`Scenario.replace`): types, finite values in physically meaningful ranges, and consistency
(the output step a whole multiple of the step, at least one output step in the run, the settle
and command-step times inside the run, the commanded targets physical, the number of steps
bounded). :meth:`Scenario.history_size` estimates what the time histories of a run need, so that a
run too long for the machine is refused before anything is allocated.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from fahv.config import ConfigError, TomlConfig, check_choice, check_fields, check_int, \
    check_range, from_mapping, read_toml, show
from fahv.vehicle.parameters import AERO_COEFFICIENTS, LAYOUT
from fahv.vehicle.uncertainty import UNCERTAINTY_CASES

__all__ = ["InitialState", "TRIM_CHOICES", "Commands", "Prefilters", "Scenario", "paper_scenario", "load_scenario",
           "DURATION_MAX", "DT_MIN", "DT_MAX", "MAX_STEPS", "SEED_MAX", "available_memory"]

#: Longest run, s (about 28 h of flight: far beyond any manoeuvre of this model).
DURATION_MAX = 1e5
#: Smallest and largest integration step, s (the convergence study uses 0.005 s).
DT_MIN, DT_MAX = 1e-5, 0.05
#: Most integration steps of one run (at ~25 us per step, about 40 min of compute).
MAX_STEPS = 100_000_000
#: Largest seed (the noise key is a signed 64-bit integer).
SEED_MAX = 2 ** 63 - 1
#: Fraction of the available memory the time histories of one run may take.
MEMORY_FRACTION = 0.5
# bytes per stored value: the output arrays, then the table and the hstack copy made on export
_BYTES_PER_VALUE = 8 * 3
_ETA_NAMES = ("eta1", "eta1dot", "eta2", "eta2dot", "eta3", "eta3dot")
#: How the initial plant state is set (:attr:`InitialState.trim`): the explicit values, the level
#: trim of the vehicle parameter set, or the level trim of the truth model.
TRIM_CHOICES = ("off", "vehicle", "truth")
#: The shorthand ``initial_state = "trim"`` (a file) or ``Scenario(initial_state="trim")``.
TRIM_SHORTHAND = "trim"
# stored states and diagnostics of a run of the paper's controller (for estimates in messages)
_TYPICAL_SIGNALS = 70


def available_memory() -> int:
    """Bytes of memory available to a new allocation (``MemAvailable``; total memory if unknown)."""
    try:
        with open("/proc/meminfo", "rb") as fh:
            for line in fh:
                if line.startswith(b"MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        import os

        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 * 1024 ** 3


def _gib(n: float) -> str:
    return f"{n / 1024 ** 3:.3g} GiB" if n >= 1024 ** 3 else f"{n / 1024 ** 2:.3g} MiB"


@dataclass(frozen=True)
class InitialState:
    """Initial plant state (the paper's Mach-8 cruise): ft/s, ft, rad, rad, rad/s, modal
    coordinates and rates.

    Every value must be finite and physical: 0 < V <= 30000 ft/s, 0 <= h <= 500000 ft,
    |gamma|, |alpha| <= pi/2 rad, |q| <= 10 rad/s, modal coordinates within +/-100 and their
    rates within +/-10000 1/s. The flight envelope of the run is checked when it is prepared.

    ``trim`` (one of :data:`TRIM_CHOICES`) says where the run starts:

    - ``"off"`` (default): at the values given here (the paper scenario: the paper's state,
      an exact level trim of the shipped parameter set only);
    - ``"vehicle"``: at the level trim (:func:`fahv.vehicle.trim.trim_level`) of the run's
      vehicle parameter set (the nominal set the controller uses, with any changed coefficient)
      at ``V`` and ``h``: gamma = q = 0, alpha and the static bending eta from the trim, modal
      rates 0, the actuators at the trim inputs. The controller's alpha_hat(0) comes from the
      same trim, so its estimates agree with the initial state;
    - ``"truth"``: at the level trim of the truth model (the set perturbed by the scenario's
      uncertainty, the profile's density scale applied), so the plant starts in equilibrium
      under uncertainty too (the controller still initialises from its nominal model).

    With a trim, ``gamma``, ``alpha``, ``q`` and ``eta`` are computed: leave them out (a value
    other than the default is refused). ``initial_state = "trim"`` in a file (or
    ``Scenario(initial_state="trim")``) is short for ``trim = "vehicle"`` at the default V, h.
    """

    V: float = 7846.4
    h: float = 85000.0
    gamma: float = 0.0
    alpha: float = 0.0219
    q: float = 0.0
    eta: tuple[float, float, float, float, float, float] = (0.594, 0.0, -0.0976, 0.0, -0.0335, 0.0)
    trim: str = "off"

    def __post_init__(self) -> None:
        check_fields(self, "initial_state")
        check_choice("initial_state.trim", self.trim, TRIM_CHOICES)
        check_range("initial_state.V", self.V, 0.0, 3e4, lo_open=True, unit="ft/s")
        check_range("initial_state.h", self.h, 0.0, 5e5, unit="ft")
        check_range("initial_state.gamma", self.gamma, -math.pi / 2, math.pi / 2, unit="rad")
        check_range("initial_state.alpha", self.alpha, -math.pi / 2, math.pi / 2, unit="rad")
        check_range("initial_state.q", self.q, -10.0, 10.0, unit="rad/s")
        for i, (name, v) in enumerate(zip(_ETA_NAMES, self.eta)):
            lim = 1e4 if name.endswith("dot") else 100.0
            check_range(f"initial_state.eta[{i}] ({name})", v, -lim, lim)
        if self.trim != "off":
            for f in dataclasses.fields(self):
                if f.name in ("V", "h", "trim"):
                    continue
                default = f.default
                if getattr(self, f.name) != default:
                    raise ConfigError(
                        f"key 'initial_state.{f.name}' = {show(getattr(self, f.name))} is computed "
                        f"by the trim (initial_state.trim = {self.trim!r}); leave it out, or set "
                        "trim = 'off' to give the initial state explicitly")

    def as_array(self):
        """The 11 plant states (:data:`fahv.vehicle.eom.STATE_NAMES`) as a float array."""
        import numpy as np
        return np.array([self.V, self.h, self.gamma, self.alpha, self.q, *self.eta], dtype=float)


@dataclass(frozen=True)
class Commands:
    """Step commands applied through the prefilters at ``t_step`` (the paper's +1000 ft/s,
    +10000 ft at t = 0).

    |V_step| <= 30000 ft/s, |h_step| <= 500000 ft and 0 <= t_step <= 1e5 s; the scenario checks that
    ``t_step`` falls inside the run and the targets are physical.
    """

    V_step: float = 1000.0   # ft/s
    h_step: float = 10000.0  # ft
    t_step: float = 0.0      # s

    def __post_init__(self) -> None:
        check_fields(self, "commands")
        check_range("commands.V_step", self.V_step, -3e4, 3e4, unit="ft/s")
        check_range("commands.h_step", self.h_step, -5e5, 5e5, unit="ft")
        check_range("commands.t_step", self.t_step, 0.0, DURATION_MAX, unit="s")


@dataclass(frozen=True)
class Prefilters:
    """Second-order reference prefilters on the V and h commands (docs/simulation.md; values
    ours). Natural frequencies in (0, 100] rad/s, damping ratios in (0, 10].

    A faster velocity prefilter saturates the thrust.
    """

    V_omega: float = 0.03   # rad/s
    V_zeta: float = 0.95
    h_omega: float = 0.03   # rad/s
    h_zeta: float = 0.95

    def __post_init__(self) -> None:
        check_fields(self, "prefilters")
        for f in dataclasses.fields(self):
            hi, unit = (100.0, "rad/s") if f.name.endswith("omega") else (10.0, "")
            check_range(f"prefilters.{f.name}", getattr(self, f.name), 0.0, hi, lo_open=True,
                        unit=unit)


@dataclass(frozen=True)
class Scenario(TomlConfig):
    """A closed-loop simulation scenario.

    Attributes
    ----------
    name : str
    description : str
    duration : float
        Simulated time, s, in (0, :data:`DURATION_MAX`]; at least one output step, and at most
        :data:`MAX_STEPS` integration steps.
    dt : float
        Fixed RK4 step, s, in [:data:`DT_MIN`, :data:`DT_MAX`] (chosen by the step-size
        convergence study, see the tests).
    output_dt : float
        Spacing of the stored time histories, s (a whole multiple of ``dt``, at most
        ``duration``).
    settle_time : float
        Measures marked "settled" are taken after this time (the paper's 10 s); below
        ``duration``.
    uncertainty : str
        Named case ``nominal``, ``plus30``, ``minus30`` or ``random30``.
    perturbation : dict
        Explicit coefficient errors (name -> d in [-1, 1], or one per element of a vector
        coefficient), applied on top of the named case.
    seed : int
        Seeds theta(0), the noise of the realism profile and, for ``random30``, the coefficient
        draw; in [0, 2^63 - 1].
    profile : str
        Realism profile: ``ideal`` (the paper's loop), ``realistic`` or a TOML file
        (:mod:`fahv.sim.profiles`).
    profile_overrides : dict
        Entries of the profile replaced for this scenario, in the profile's layout
        (e.g. ``{"sensors": {"h": {"sigma": 0.5}}}``).
    initial_state, commands, prefilters
        See the section classes; ``initial_state="trim"`` is short for
        ``InitialState(trim="vehicle")`` (start at the vehicle's level trim at the default V, h).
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
        if isinstance(self.initial_state, str):
            object.__setattr__(self, "initial_state", _initial_state_shorthand(self.initial_state))
        check_fields(self)
        check_range("dt", self.dt, DT_MIN, DT_MAX, unit="s")
        if isinstance(self.duration, float) and math.isfinite(self.duration) \
                and self.duration > DURATION_MAX:
            steps = self.duration / self.dt
            samples = steps / max(self.output_dt / self.dt, 1.0)
            raise ConfigError(
                f"key 'duration' = {self.duration!r} s is outside the allowed range (0, "
                f"{DURATION_MAX:g}] s: with dt = {self.dt} s it would be {steps:.3g} RK4 steps and "
                f"{samples:.3g} stored samples, about {_gib(samples * _TYPICAL_SIGNALS * 8)} of "
                f"time histories ({_TYPICAL_SIGNALS} signals)")
        check_range("duration", self.duration, 0.0, DURATION_MAX, lo_open=True, unit="s")
        check_range("output_dt", self.output_dt, self.dt, DURATION_MAX, unit="s")
        ratio = self.output_dt / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ConfigError(f"key 'output_dt' = {self.output_dt} must be a whole multiple of "
                              f"dt = {self.dt}")
        if self.duration < self.output_dt:
            raise ConfigError(
                f"key 'duration' = {self.duration!r} s is shorter than one output step "
                f"(key 'output_dt' = {self.output_dt!r} s; dt = {self.dt} s): the run would "
                "compute and store nothing; give a longer duration or a smaller output_dt")
        if self.n_steps > MAX_STEPS:
            raise ConfigError(
                f"key 'duration' = {self.duration!r} s with dt = {self.dt} s is {self.n_steps:.3g} "
                f"RK4 steps, more than the {MAX_STEPS:.0e} allowed; shorten the duration or "
                "raise dt")
        check_range("settle_time", self.settle_time, 0.0, unit="s")
        if self.settle_time >= self.duration:
            raise ConfigError(
                f"key 'settle_time' = {self.settle_time!r} s must be below duration = "
                f"{self.duration!r} s (the settled measures are taken after it); give a longer "
                "duration or a smaller settle_time")
        check_choice("uncertainty", self.uncertainty, UNCERTAINTY_CASES)
        if isinstance(self.seed, int) and self.seed < 0:
            raise ConfigError(f"key 'seed' = {self.seed} must be >= 0")
        check_int("seed", self.seed, 0, SEED_MAX)
        self._check_perturbation()
        if not self.profile:
            raise ConfigError("key 'profile' must name a realism profile ('ideal', 'realistic') "
                              "or a TOML file, got ''")
        self._check_commands()
        self._check_profile_overrides()

    def _check_perturbation(self) -> None:
        for name, d in self.perturbation.items():
            if name not in AERO_COEFFICIENTS:
                raise ConfigError(f"key 'perturbation.{name}': only the T, D, L, M coefficients may "
                                  f"be perturbed; allowed: {list(AERO_COEFFICIENTS)}")
            vals = list(d) if isinstance(d, (list, tuple)) else [d]
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                raise ConfigError(f"key 'perturbation.{name}' must be a number or a list of numbers"
                                  f" (relative errors), got {show(d)}")
            n = LAYOUT[name].stop - LAYOUT[name].start
            if isinstance(d, (list, tuple)) and len(vals) != n:
                what = "a number" if n == 1 else f"a number or a list of {n} numbers"
                raise ConfigError(f"key 'perturbation.{name}' must be {what} (relative errors), "
                                  f"got {show(d)}")
            for v in vals:
                check_range(f"perturbation.{name}", v, -1.0, 1.0)

    def _check_commands(self) -> None:
        c, x0 = self.commands, self.initial_state
        if c.t_step >= self.duration:
            raise ConfigError(f"key 'commands.t_step' = {c.t_step!r} s must be below duration = "
                              f"{self.duration!r} s (the step would never be commanded)")
        if not x0.V + c.V_step > 0.0:
            raise ConfigError(f"key 'commands.V_step' = {c.V_step!r} ft/s commands V = "
                              f"{x0.V + c.V_step:g} ft/s from initial_state.V = {x0.V:g} ft/s; the "
                              "commanded velocity must be > 0")
        if not x0.h + c.h_step >= 0.0:
            raise ConfigError(f"key 'commands.h_step' = {c.h_step!r} ft commands h = "
                              f"{x0.h + c.h_step:g} ft from initial_state.h = {x0.h:g} ft; the "
                              "commanded altitude must be >= 0")

    def _check_profile_overrides(self) -> None:
        if not self.profile_overrides:
            return
        from fahv.sim.profiles import PROFILES, profile_preset

        if self.profile in PROFILES:  # a profile file is checked when the run is prepared
            profile_preset(self.profile).with_overrides(self.profile_overrides)

    @classmethod
    def from_toml(cls, path: str | Path) -> "Scenario":
        """Load and validate a scenario file (``initial_state = "trim"`` accepted as shorthand).

        Parameters
        ----------
        path : str or Path
            The file (UTF-8 TOML).

        Raises
        ------
        ConfigError
            For a file problem, an empty file, or an invalid key or value (naming the file).
        """
        data = read_toml(path)
        if not data:
            raise ConfigError(f"{path}: the file holds no settings (empty or comments only); "
                              f"write at least one key of {cls.__name__}")
        try:
            return from_mapping(cls, _expand_shorthand(data), source=str(path))
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None

    def replace(self, **changes: Any) -> "Scenario":
        """A validated copy with fields changed (``initial_state="trim"`` accepted).

        Parameters
        ----------
        **changes
            As for :meth:`fahv.config.TomlConfig.replace` (``section__field=value`` for a field of
            a section, e.g. ``initial_state__trim="vehicle"``).
        """
        if isinstance(changes.get("initial_state"), str):
            changes["initial_state"] = _initial_state_shorthand(changes["initial_state"])
        return super().replace(**changes)

    @property
    def n_steps(self) -> int:
        """Integration steps of the run, ``round(duration / dt)``."""
        return int(round(self.duration / self.dt))

    @property
    def decimation(self) -> int:
        """Integration steps per stored output sample, ``round(output_dt / dt)``."""
        return int(round(self.output_dt / self.dt))

    def history_size(self, n_signals: int, decimation: int | None = None) -> tuple[int, int]:
        """Stored samples and bytes the time histories of a run of this scenario need.

        Parameters
        ----------
        n_signals : int
            Stored states plus diagnostics per sample.
        decimation : int, optional
            Steps per sample (default :attr:`decimation`).

        Returns
        -------
        (samples, bytes)
            Bytes count the output arrays and the copies made when the run is exported.
        """
        decim = decimation or self.decimation
        samples = self.n_steps // decim + 2
        return samples, samples * max(n_signals, 1) * _BYTES_PER_VALUE

    def check_history_size(self, n_signals: int, *, available: int | None = None) -> None:
        """Refuse a run whose time histories would not fit in memory, before allocating them.

        Parameters
        ----------
        n_signals : int
            Stored states plus diagnostics per sample.
        available : int, optional
            Bytes available (default: :func:`available_memory`).

        Raises
        ------
        ConfigError
            Naming ``duration`` and ``output_dt``, the estimate and the memory available.
        """
        samples, need = self.history_size(n_signals)
        avail = available_memory() if available is None else available
        if need > MEMORY_FRACTION * avail:
            raise ConfigError(
                f"key 'duration' = {self.duration!r} s with output_dt = {self.output_dt} s stores "
                f"{samples:.3g} samples of {n_signals} signals: about {_gib(need)} of time "
                f"histories, more than {MEMORY_FRACTION:.0%} of the {_gib(avail)} of memory "
                "available; shorten the duration or raise output_dt")


def _initial_state_shorthand(value: str) -> InitialState:
    """``"trim"`` -> the level trim of the vehicle at the default V and h."""
    if value != TRIM_SHORTHAND:
        raise ConfigError(f"key 'initial_state' = {show(value)} must be a table or "
                          f"{TRIM_SHORTHAND!r} (the level trim of the vehicle at the default V, h)")
    return InitialState(trim="vehicle")


def _expand_shorthand(data: dict) -> dict:
    if isinstance(data.get("initial_state"), str):
        data = dict(data)
        data["initial_state"] = _initial_state_shorthand(data["initial_state"])
    return data


def paper_scenario(**changes: Any) -> Scenario:
    """The paper's scenario (its simulation study), optionally with fields changed.

    Parameters
    ----------
    **changes
        Fields to change, as for :meth:`Scenario.replace` (validated).
    """
    ref = resources.files("fahv") / "data" / "scenarios" / "paper.toml"
    with resources.as_file(ref) as p:
        sc = Scenario.from_toml(p)
    return sc.replace(**changes) if changes else sc


def load_scenario(spec: str | Path) -> Scenario:
    """A shipped scenario by name (a file of ``data/scenarios``: ``"paper"`` and the manoeuvre
    library ``"descent"``, ``"climb"``, ``"climb-decelerating"``, ``"descent-accelerating"``,
    ``"paper-prefilters-0.06"``, ``"paper-prefilters-0.1"``) or a scenario TOML file.

    Parameters
    ----------
    spec : str or path
        A shipped name, or the path of a TOML file (a name wins over a file of the same name in
        the working folder only when no such file exists).

    Raises
    ------
    ConfigError
        Neither a shipped name nor a readable, valid scenario file (the message lists the names).
    """
    name = str(spec)
    if name == "paper":
        return paper_scenario()
    folder = resources.files("fahv") / "data" / "scenarios"
    shipped = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))
    if name in shipped and not Path(name).is_file():
        with resources.as_file(folder / f"{name}.toml") as p:
            return Scenario.from_toml(p)
    if not Path(name).is_file() and not name.endswith(".toml"):
        raise ConfigError(f"scenario {name!r} is neither a shipped scenario {shipped} nor a file")
    return Scenario.from_toml(spec)
