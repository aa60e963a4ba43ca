"""``simulate(vehicle, controller, scenario)``: one closed-loop run, compiled end to end.

The Python layer assembles each block's arrays (truth model, sensors, actuators, gust, references,
the controller's own), checks the step size, and wraps the output of the compiled loop
(:mod:`fahv.sim.loop`) in a :class:`~fahv.sim.results.SimulationResult`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import time
import types
from os import PathLike
from typing import Any, Mapping

import numpy as np

from fahv.config import ConfigError, check_range, show
from fahv.control.base import ControllerBlock
from fahv.control.fuzzy_backstepping import FuzzyBacksteppingController
from fahv.control.references import (N_REFERENCE_PARAMETERS, REFERENCE_PARAMETER_NAMES,
                                     REFERENCE_STATE_NAMES, N_REFERENCES, reference_outputs)
from fahv.control.settings import ControllerSettings, load_controller
from fahv.sim import loop as lp
from fahv.sim.profiles import RealismProfile, Sensors, load_profile
from fahv.sim.requirements import Requirements, default_requirements
from fahv.sim.results import SimulationResult
from fahv.sim.scenario import Scenario, load_scenario, paper_scenario
from fahv.sim.stability import check_step_size
from fahv.vehicle.actuators import ACTUATOR_STATE_NAMES, A_DE, A_PHI
from fahv.vehicle.envelope import BOUND_NAMES, CODE_INSIDE, Envelope, envelope_check, \
    envelope_violation
from fahv.vehicle.eom import STATE_NAMES
from fahv.vehicle.parameters import I_RHO0, VehicleParameters, default_parameters, load_parameters
from fahv.vehicle.sensors import N_SENSORS, SENSOR_NAMES, true_signals
from fahv.vehicle.trim import TrimError, trim_level
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

__all__ = ["simulate", "prepare", "run_prepared", "PreparedRun", "truth_parameters",
           "resolve_inputs", "as_controller_block", "closed_loop_state_names"]


@dataclasses.dataclass(frozen=True)
class PreparedRun:
    """Everything the compiled loop needs for one run (arrays), plus the objects they came from.

    Attributes
    ----------
    z0 : ndarray
        Initial closed-loop state (layout in :mod:`fahv.sim.loop`).
    p_truth : ndarray
        Truth-model parameter array (perturbed, density-scaled).
    blocks : tuple
        ``(sensor, actuator, gust, reference, loop)`` parameter arrays.
    key : ndarray of int64 (2,)
        Noise key ``(seed, run)``.
    ctrl : tuple
        ``(pc, data)`` of the controller kernel.
    env : ndarray
        Envelope array.
    loop : CompiledLoop
        The loop compiled for the controller's kernel.
    state_sel : ndarray of int
        Closed-loop state indices stored in the time histories.
    state_columns, diag_columns : tuple of str
        Names of the stored states and of the loop + controller diagnostics.
    """

    z0: np.ndarray
    p_truth: np.ndarray
    blocks: tuple
    key: np.ndarray
    ctrl: tuple
    env: np.ndarray
    loop: Any
    vehicle: VehicleParameters
    truth: VehicleParameters
    controller: ControllerBlock
    scenario: Scenario
    profile: RealismProfile
    envelope: Envelope
    requirements: Requirements
    state_sel: np.ndarray
    state_columns: tuple
    diag_columns: tuple

    @property
    def all_blocks(self) -> tuple:
        """``(p_truth, sensor, actuator, gust, reference, loop, key)`` as the loop takes them."""
        return (self.p_truth, *self.blocks, self.key)


def as_controller_block(controller, theta0=None) -> ControllerBlock:
    """A controller block from a block, settings, a preset name or a settings file."""
    if isinstance(controller, ControllerBlock):
        if theta0 is not None:
            raise ConfigError("theta0 applies only to the fuzzy backstepping controller settings")
        return controller
    if isinstance(controller, str):
        from fahv.control.presets import block_preset

        block = block_preset(controller)
        if block is not None:
            return as_controller_block(block, theta0)
    if controller is None:
        controller = load_controller("default")
    elif not isinstance(controller, ControllerSettings):
        controller = load_controller(controller)
    return FuzzyBacksteppingController(controller, theta0=theta0)


def resolve_inputs(vehicle, controller, scenario):
    """Defaults and names/paths turned into (VehicleParameters, ControllerSettings or block,
    Scenario).

    Parameters
    ----------
    vehicle : VehicleParameters, path or None
        Nominal parameter set or a TOML file (default: the shipped set).
    controller : ControllerBlock, ControllerSettings, preset name, path or None
        Default: the ``default`` preset.
    scenario : Scenario, ``"paper"``, path or None
        Default: the paper scenario.

    Raises
    ------
    ConfigError
        For an argument of the wrong kind, and for every problem of a file it names.
    """
    for name, value, kinds in (("vehicle", vehicle, (VehicleParameters, str, PathLike)),
                               ("controller", controller,
                                (ControllerSettings, ControllerBlock, str, PathLike)),
                               ("scenario", scenario, (Scenario, str, PathLike))):
        if value is not None and not isinstance(value, kinds):
            raise ConfigError(f"{name} must be one of {[k.__name__ for k in kinds]} or None, got "
                              f"{type(value).__name__}")
    if vehicle is None:
        vehicle = default_parameters()
    elif not isinstance(vehicle, VehicleParameters):
        vehicle = load_parameters(vehicle)
    if controller is None:
        controller = load_controller("default")
    elif not isinstance(controller, (ControllerSettings, ControllerBlock)):
        from fahv.control.presets import block_preset

        controller = block_preset(str(controller)) or load_controller(controller)
    if scenario is None:
        scenario = paper_scenario()
    elif not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return vehicle, controller, scenario


def truth_parameters(vehicle: VehicleParameters, scenario: Scenario) -> VehicleParameters:
    """The truth-model parameter set of a scenario: its named case, then its explicit perturbation.

    For ``random30`` the coefficient draw uses the scenario's seed.
    """
    pert: dict[str, Any] = dict(uncertainty_case(scenario.uncertainty, scenario.seed))
    pert.update(scenario.perturbation)
    return apply_perturbation(vehicle, pert)


def _butterworth_highpass(omega_c: float, dt: float) -> tuple[float, ...]:
    """(b0, b1, b2, a1, a2) of a second-order Butterworth high-pass, bilinear with prewarping."""
    K = math.tan(0.5 * omega_c * dt)
    s2 = math.sqrt(2.0)
    norm = 1.0 / (1.0 + s2 * K + K * K)
    return norm, -2.0 * norm, norm, 2.0 * (K * K - 1.0) * norm, (1.0 - s2 * K + K * K) * norm


def _loop_parameters(scenario, profile, requirements, block, n_work, max_delay, u0):
    dt = scenario.dt
    fc = profile.flight_computer
    hp = _butterworth_highpass(requirements.oscillation_cutoff, dt)
    values = {
        "sampled": float(fc.mode == "sampled"), "sample_steps": float(fc.sample_steps(dt)),
        "computation_delay": float(fc.mode == "sampled" and fc.computation_delay),
        "t_settle": scenario.settle_time,
        "t_final_window": max(0.0, scenario.duration - requirements.final_window),
        "hp_b0": hp[0], "hp_b1": hp[1], "hp_b2": hp[2], "hp_a1": hp[3], "hp_a2": hp[4],
        "i_alpha_hat": float(block.estimates.get("alpha_hat", -1)),
        "i_gamma_hat": float(block.estimates.get("gamma_hat", -1)),
        "n_work": float(n_work), "delay_capacity": float(max_delay + 1 if max_delay else 0),
        "phi0": u0[0], "delta_e0": u0[1],
        "ideal_sensors": float(profile.sensors == Sensors()),
        "static_hardware": float(profile.actuators.elevator.model == "ideal"
                                 and profile.actuators.fuel.model == "ideal"
                                 and profile.gust.kind == "none"),
    }
    assert len(values) == lp.N_LOOP_PARAMETERS
    return np.array([values[n] for n in lp.LOOP_PARAMETER_NAMES])


def _reference_parameters(scenario: Scenario) -> np.ndarray:
    x0 = scenario.initial_state
    c, f = scenario.commands, scenario.prefilters
    values = {"V_cmd0": x0.V, "V_step": c.V_step, "h_cmd0": x0.h, "h_step": c.h_step,
              "t_step": c.t_step, "V_omega": f.V_omega, "V_zeta": f.V_zeta,
              "h_omega": f.h_omega, "h_zeta": f.h_zeta}
    assert len(values) == N_REFERENCE_PARAMETERS
    return np.array([values[n] for n in REFERENCE_PARAMETER_NAMES])


def _initial_measurements(x0, ps, key, max_delay) -> np.ndarray:
    """What the sensors read at t = 0 (noise sample 0): the controller initialises from it."""
    truth = np.zeros(N_SENSORS)
    true_signals(x0, truth)
    buf = np.zeros((N_SENSORS, (max_delay + 1 if max_delay else 0) + 1))
    lagged = np.zeros(N_SENSORS)
    lp.push_delay_buffer(truth, truth, ps, buf, 0, lagged)
    y0 = np.zeros(N_SENSORS)
    lp.measure(truth, truth, ps, buf, 0, 0, key, lagged, y0)
    return y0


def _initial_state(scenario, initial_offset) -> np.ndarray:
    x0 = scenario.initial_state.as_array()
    if initial_offset is None:
        return x0
    if not isinstance(initial_offset, Mapping):
        raise ConfigError(f"initial_offset must be a mapping of state name -> offset, got "
                          f"{show(initial_offset)}")
    for k, v in initial_offset.items():
        if k not in STATE_NAMES:
            raise ConfigError(f"unknown initial-state offset {k!r}; allowed: {list(STATE_NAMES)}")
        check_range(f"initial_offset.{k}", v)
        x0[STATE_NAMES.index(k)] += float(v)
    return x0


#: The scenario key of each plant state (the modal coordinates are the entries of ``eta``).
_STATE_KEYS = {n: f"initial_state.{n}" for n in STATE_NAMES[:5]}
_STATE_KEYS.update({n: f"initial_state.eta[{i}]" for i, n in enumerate(STATE_NAMES[5:])})


def _check_against_envelope(x0: np.ndarray, scenario: Scenario, envelope: Envelope) -> None:
    """The initial state inside the envelope and the commanded targets inside its V, h bounds."""
    for i, v in enumerate(x0):
        if not math.isfinite(v):
            raise ConfigError(f"key '{_STATE_KEYS[STATE_NAMES[i]]}': the initial state (with its "
                              f"offset) is not finite: {v!r}")
    code = int(envelope_check(x0, envelope.to_array()))
    if code != CODE_INSIDE:
        qty = BOUND_NAMES[code - 1].rsplit("_", 1)[0]
        raise ConfigError(f"key '{_STATE_KEYS[qty]}': the initial state is outside the flight "
                          f"envelope: {envelope_violation(x0, envelope)}")
    c = scenario.commands
    for key, qty, target, lo, hi, unit in (
            ("commands.V_step", "V", x0[0] + c.V_step, envelope.V_min, envelope.V_max, "ft/s"),
            ("commands.h_step", "h", x0[1] + c.h_step, envelope.h_min, envelope.h_max, "ft")):
        if not lo <= target <= hi:
            raise ConfigError(f"key '{key}' commands {qty} = {target:g} {unit}, outside the flight "
                              f"envelope [{lo:g}, {hi:g}] {unit}")


def _check_theta0(theta0) -> None:
    if theta0 is None:
        return
    if isinstance(theta0, (str, bytes, Mapping)) or not hasattr(theta0, "__len__") \
            or len(theta0) != 4:
        raise ConfigError("theta0 must be 4 arrays (V, gamma, alpha, q weights), got "
                          f"{show(theta0)}")
    for k, arr in enumerate(theta0):
        try:
            a = np.asarray(arr, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"theta0[{k}] must be an array of numbers, got {show(arr)}") from None
        if a.ndim != 1 or not np.all(np.isfinite(a)):
            raise ConfigError(f"theta0[{k}] must be a 1-D array of finite numbers, got "
                              f"{show(arr)}")


def _check_noise_key(noise_key):
    if noise_key is None:
        return
    ok = (not isinstance(noise_key, (str, bytes)) and hasattr(noise_key, "__len__")
          and len(noise_key) == 2
          and all(isinstance(k, numbers.Integral) and not isinstance(k, bool)
                  and 0 <= k <= 2 ** 63 - 1 for k in noise_key))
    if not ok:
        raise ConfigError(f"noise_key must be two integers in [0, 2^63 - 1], got {show(noise_key)}")


def _trim(x0, vehicle, scenario):
    try:
        return trim_level(x0[0], x0[1], vehicle)
    except TrimError as exc:
        raise ConfigError(
            f"no level trim at the initial state (initial_state.V = {x0[0]:g} ft/s, "
            f"initial_state.h = {x0[1]:g} ft) of parameter set {vehicle.name!r} "
            f"({vehicle.source}): {exc}") from None


def prepare(vehicle: VehicleParameters | str | None = None,
            controller: ControllerBlock | ControllerSettings | str | None = None,
            scenario: Scenario | str | None = None, *, profile: RealismProfile | str | None = None,
            envelope: Envelope | None = None, truth: VehicleParameters | None = None,
            initial_offset: Mapping[str, float] | None = None,
            theta0: tuple[np.ndarray, ...] | None = None,
            requirements: Requirements | None = None, noise_key: tuple[int, int] | None = None,
            check_step: bool = True) -> PreparedRun:
    """Assemble the arrays of one run (used by :func:`simulate` and the batch runner).

    The arguments are those of :func:`simulate`; ``noise_key`` is the ``(seed, run)`` key of the
    noise (default ``(scenario.seed, 0)``) and ``check_step`` runs the step-size check.
    """
    vehicle, controller, scenario = resolve_inputs(vehicle, controller, scenario)
    for name, value, kind in (("envelope", envelope, Envelope), ("truth", truth, VehicleParameters),
                              ("requirements", requirements, Requirements)):
        if value is not None and not isinstance(value, kind):
            raise ConfigError(f"{name} must be of type {kind.__name__} or None, got "
                              f"{type(value).__name__}")
    _check_theta0(theta0)
    _check_noise_key(noise_key)
    block = as_controller_block(controller, theta0)
    prof = load_profile(profile if profile is not None else scenario.profile)
    prof = prof.with_overrides(scenario.profile_overrides)
    requirements = requirements or default_requirements()
    envelope = envelope or Envelope()
    dt = scenario.dt
    if requirements.oscillation_cutoff * dt >= math.pi * 0.9:
        raise ConfigError(
            f"requirements {requirements.name!r}: key 'measures.oscillation_cutoff' = "
            f"{requirements.oscillation_cutoff:g} rad/s is beyond 0.9 x the Nyquist frequency "
            f"pi/dt = {math.pi / dt:.4g} rad/s of dt = {dt} s")
    truth = truth if truth is not None else truth_parameters(vehicle, scenario)
    p_truth = truth.to_array()
    p_truth[I_RHO0] *= prof.atmosphere.density_scale
    x0 = _initial_state(scenario, initial_offset)
    _check_against_envelope(x0, scenario, envelope)
    trim = _trim(x0, vehicle, scenario)
    u0 = np.array([trim.phi, trim.delta_e])

    ps = prof.sensors.parameter_array(dt)
    max_delay = prof.sensors.max_delay_steps(dt)
    from fahv.control.fuzzy_backstepping import controller_limits
    pa = prof.actuators.parameter_array((envelope.phi_act_min, envelope.phi_act_max),
                                        controller_limits(envelope, vehicle.k_ec))
    pg = prof.gust.parameter_array()
    pr = _reference_parameters(scenario)
    key = np.array(noise_key if noise_key is not None else (scenario.seed, 0), dtype=np.int64)
    if key.shape != (2,) or key.min() < 0:
        raise ConfigError(f"noise_key must be two non-negative integers, got {noise_key!r}")

    y0 = _initial_measurements(x0, ps, key, max_delay)
    xr0 = np.array([x0[0], 0.0, x0[1], 0.0])
    r0 = np.zeros(N_REFERENCES)
    reference_outputs(0.0, xr0, pr, r0)
    arrays = block.build(vehicle, scenario, envelope, y0, r0, u0)
    sizes = getattr(block, "theta_sizes", None)
    if theta0 is not None and sizes is not None:
        for k, (arr, n) in enumerate(zip(theta0, sizes)):
            if np.size(arr) != n:
                raise ConfigError(f"theta0[{k}] must have {n} weights, got {np.size(arr)}")
    if not np.all(np.isfinite(arrays.x0)):
        bad = [block.state_names[i] if i < len(block.state_names) else f"state {i}"
               for i in np.flatnonzero(~np.isfinite(arrays.x0))]
        raise ConfigError(f"controller {block.name!r}: non-finite initial state {bad}")
    pl = _loop_parameters(scenario, prof, requirements, block, arrays.n_work, max_delay, u0)
    if check_step:
        check_step_size(vehicle, x0, dt, prof, block, pl)

    z0 = np.zeros(lp.Z_CTRL + arrays.x0.size)
    z0[lp.Z_PLANT:lp.Z_ACT] = x0
    z0[lp.Z_ACT + A_DE] = u0[1]
    z0[lp.Z_ACT + A_PHI] = u0[0]
    true_signals(x0, z0[lp.Z_SENS:lp.Z_GUST])
    z0[lp.Z_REF:lp.Z_CTRL] = xr0
    z0[lp.Z_CTRL:] = arrays.x0

    n_stored = block.stored_states if block.stored_states is not None else arrays.x0.size
    sel = np.concatenate([np.arange(lp.Z_ACT + 3), np.arange(lp.Z_REF, lp.Z_CTRL + n_stored)])
    state_columns = (tuple(STATE_NAMES) + ACTUATOR_STATE_NAMES + REFERENCE_STATE_NAMES
                     + tuple(block.state_names[:n_stored]))
    diag_columns = lp.LOOP_DIAG_NAMES + tuple(block.diag_names)
    scenario.check_history_size(sel.size + len(diag_columns))
    return PreparedRun(z0=z0, p_truth=p_truth, blocks=(ps, pa, pg, pr, pl), key=key,
                       ctrl=(arrays.params, arrays.data), env=envelope.to_array(),
                       loop=lp.compile_loop(block.kernel), vehicle=vehicle, truth=truth,
                       controller=block, scenario=scenario, profile=prof, envelope=envelope,
                       requirements=requirements, state_sel=sel.astype(np.int64),
                       state_columns=state_columns, diag_columns=diag_columns)


def simulate(vehicle: VehicleParameters | str | None = None,
             controller: ControllerBlock | ControllerSettings | str | None = None,
             scenario: Scenario | str | None = None, *, profile: RealismProfile | str | None = None,
             envelope: Envelope | None = None, truth: VehicleParameters | None = None,
             initial_offset: Mapping[str, float] | None = None,
             theta0: tuple[np.ndarray, ...] | None = None,
             requirements: Requirements | None = None) -> SimulationResult:
    """Simulate the closed loop: the FAHV flown by a controller through sensors and actuators.

    Parameters
    ----------
    vehicle : VehicleParameters or path, optional
        Nominal parameter set (default: the shipped set). The controller always uses it.
    controller : ControllerBlock, ControllerSettings, preset name or path, optional
        Default: the ``default`` preset of the adaptive IT2 fuzzy backstepping controller. A
        :class:`~fahv.control.base.ControllerBlock` plugs in any controller.
    scenario : Scenario, ``"paper"`` or path, optional
        Default: the paper scenario.
    profile : RealismProfile, ``"ideal"``, ``"realistic"`` or path, optional
        Sensors, flight computer, actuators and disturbances; default: the scenario's profile
        (``ideal`` for the paper scenario). The scenario's ``profile_overrides`` apply on top.
    envelope : Envelope, optional
        Flight envelope and actuator limits.
    truth : VehicleParameters, optional
        Truth-model parameters; default: ``vehicle`` perturbed by the scenario's uncertainty.
    initial_offset : mapping, optional
        Offsets added to named plant initial states (e.g. ``{"alpha": 0.001}``).
    theta0 : tuple of 4 arrays, optional
        Initial adaptive weights (V, gamma, alpha, q) of the fuzzy controller; default drawn from
        the scenario's seed.
    requirements : Requirements, optional
        Requirements the run's measures are taken for (final window, oscillation cutoff);
        default: the shipped paper-study set.

    Returns
    -------
    SimulationResult
        Time histories, measures, status and the full configuration. A run that leaves the
        envelope or goes non-finite stops early; the result keeps everything computed up to then
        and its ``status``/``message`` say which bound, when, and the last state inside the
        envelope.

    Raises
    ------
    ConfigError
        On invalid input, and when the integration step is beyond the RK4 stability limit of the
        fastest mode (the message names the mode and the limit).
    """
    run = prepare(vehicle, controller, scenario, profile=profile, envelope=envelope, truth=truth,
                  initial_offset=initial_offset, theta0=theta0, requirements=requirements)
    return run_prepared(run)


def run_prepared(run: PreparedRun) -> SimulationResult:
    """Integrate a :class:`PreparedRun` and wrap the result.

    A run that stops early says why in its ``message``: for a departure from the envelope, which
    bound and when; for a non-finite value, which quantity went non-finite (a state, a
    derivative, a command or a diagnostic) and when; then the last state inside the envelope
    (the step before the stop, recomputed by integrating again up to it).
    """
    sc = run.scenario
    n_steps, decim = sc.n_steps, sc.decimation
    n_out = n_steps // decim + 2
    out_t = np.full(n_out, np.nan)
    out_z = np.full((n_out, run.state_sel.size), np.nan)
    out_d = np.full((n_out, len(run.diag_columns)), np.nan)
    metrics = np.zeros(lp.N_METRICS)
    z = run.z0.copy()
    t0 = time.perf_counter()
    status, steps, n_written, code = run.loop.integrate(
        z, sc.dt, n_steps, decim, run.all_blocks, run.ctrl, run.env, out_t, out_z, out_d,
        run.state_sel, metrics)
    wall = time.perf_counter() - t0
    message = ""
    last = None
    if status != lp.STATUS_OK:
        message, last = _stop_message(run, status, steps, z, out_t[:n_written], out_d[:n_written])
    return SimulationResult.from_arrays(
        t=out_t[:n_written], states=out_z[:n_written], diagnostics=out_d[:n_written],
        metrics_raw=metrics, status=status, steps_done=steps, message=message,
        final_state=z, wall_time=wall, run=run, last_state=last)


def closed_loop_state_names(run: PreparedRun) -> tuple[str, ...]:
    """Names of every entry of the closed-loop state ``z`` of a prepared run (layout of
    :mod:`fahv.sim.loop`)."""
    n_ctrl = run.z0.size - lp.Z_CTRL
    names = list(run.controller.state_names)[:n_ctrl]
    names += [f"controller state {i}" for i in range(len(names), n_ctrl)]
    return (tuple(STATE_NAMES) + tuple(ACTUATOR_STATE_NAMES)
            + tuple(f"{s} sensor lag" for s in SENSOR_NAMES) + ("gust filter",)
            + tuple(REFERENCE_STATE_NAMES) + tuple(names))


def _state_at(run: PreparedRun, n: int) -> np.ndarray:
    """The closed-loop state after ``n`` steps, integrated again (the loop is deterministic)."""
    z = run.z0.copy()
    ncol = len(run.diag_columns)
    run.loop.integrate(z, run.scenario.dt, n, n + 1, run.all_blocks, run.ctrl, run.env,
                       np.full(2, np.nan), np.full((2, run.state_sel.size), np.nan),
                       np.full((2, ncol), np.nan), run.state_sel, np.zeros(lp.N_METRICS))
    return z


def _rhs_python(run: PreparedRun, t: float, z: np.ndarray, step: int, u_hold) -> tuple:
    """The closed-loop derivative and diagnostics at ``(t, z)``, evaluated from Python.

    Uses the loop's right-hand side with fresh scratch arrays (exact for continuous flight
    computers without sensor delays; with delays or a sampled computer the delayed measurements
    or held commands are approximations). Returns ``(dz, diag)``.
    """
    p_truth, ps, pa, pg, pr, pl, key = run.all_blocks
    u0 = np.array([pl[lp.LP_PHI0], pl[lp.LP_DELTA_E0]])
    hold = np.array(u_hold, dtype=float) if u_hold is not None else u0.copy()
    scratch = (np.zeros(int(pl[lp.LP_N_WORK])), np.zeros(N_SENSORS), np.zeros(N_REFERENCES),
               u0.copy(), hold, u0.copy(),
               np.zeros((N_SENSORS, int(pl[lp.LP_DELAY_CAPACITY]) + 1)), np.zeros(N_SENSORS),
               np.zeros(N_SENSORS), np.zeros(1))
    dz = np.zeros(z.size)
    diag = np.zeros(len(run.diag_columns))
    fn = run.loop.rhs.py_func
    kernel = fn.__globals__.get("controller_step")
    if isinstance(kernel, types.MethodType):   # a kernel read from a block instance
        fn = types.FunctionType(fn.__code__, {**fn.__globals__, "controller_step":
                                              kernel.__func__}, fn.__name__)
    fn(t, z, step, run.all_blocks, run.ctrl, scratch, dz, diag[:lp.N_LOOP_DIAG],
       diag[lp.N_LOOP_DIAG:])
    return dz, diag


def _nonfinite_names(values: np.ndarray, names, skip=()) -> list[str]:
    return [f"{names[i]} = {float(values[i])!r}" for i in np.flatnonzero(~np.isfinite(values))
            if i not in skip]


def _listed(items: list[str], n: int = 4) -> str:
    return ", ".join(items[:n]) + (f" and {len(items) - n} more" if len(items) > n else "")


def _cause(dz, diag, run, names, skip) -> str:
    """The non-finite signals (commands, measurements, controller diagnostics) first: they are
    upstream of the state derivatives they make non-finite."""
    signals = _nonfinite_names(diag, run.diag_columns, skip)
    derivs = _nonfinite_names(dz, [f"d/dt {n}" for n in names])
    if signals:
        return f"signal {_listed(signals)}" + (f", then {_listed(derivs)}" if derivs else "")
    return _listed(derivs)


def _diag_unchecked(run: PreparedRun) -> set[int]:
    """Diagnostic columns the loop does not require finite (observer errors without estimates)."""
    return set(range(lp.D_ALPHA_ERROR, lp.N_LOOP_DIAG))


def _nonfinite_quantity(run, steps, z, out_t, out_d) -> tuple[str, float, bool]:
    """Which quantity went non-finite, when, and whether ``z`` is the state at that step."""
    dt = run.scenario.dt
    names = closed_loop_state_names(run)
    skip = _diag_unchecked(run)
    at_step = len(out_t) > 0 and out_t[-1] == steps * dt
    bad = _nonfinite_names(z, names)
    if bad:
        return "state " + ", ".join(bad), steps * dt, True
    if at_step:   # the loop stored the stopping step: its commands and diagnostics
        bad = _nonfinite_names(out_d[-1], run.diag_columns, skip)
        if bad:
            return "signal " + _listed(bad), steps * dt, True
    u_hold = None
    if at_step:
        u_hold = out_d[-1][[lp.D_PHI_CMD, lp.D_DELTA_E_CMD]]
    try:
        if at_step:  # the derivative at the stopping state
            dz, diag = _rhs_python(run, steps * dt, z, steps, u_hold)
            what = _cause(dz, diag, run, names, skip)
            if what:
                return what, steps * dt, True
        else:        # the RK4 step from z (steps - 1) gave a non-finite state: find the stage
            k, t = steps - 1, (steps - 1) * dt
            zs, ts = z, t
            for label, c_next in (("k1", 0.5), ("k2", 0.5), ("k3", 1.0), ("k4", None)):
                dz, diag = _rhs_python(run, ts, zs, k, u_hold)
                what = _cause(dz, diag, run, names, skip)
                if what:
                    return (f"{what} (RK4 stage {label} of the step from t = {t:.6g} s)",
                            steps * dt, False)
                if c_next is None:
                    break
                zs, ts = z + c_next * dt * dz, t + c_next * dt
                bad = _nonfinite_names(zs, names)
                if bad:
                    return (f"state {', '.join(bad)} (RK4 stage after {label} of the step from "
                            f"t = {t:.6g} s)"), steps * dt, False
            return (f"the RK4 combination of finite stages overflowed in the step from "
                    f"t = {t:.6g} s"), steps * dt, False
    except Exception:  # the Python evaluation is a diagnostic aid only
        pass
    return "a state derivative (not identified)", steps * dt, at_step


def _stop_message(run, status, steps, z, out_t, out_d):
    """The message of a stopped run and its last state inside the envelope ``(t, x)``."""
    dt = run.scenario.dt
    env = run.env
    if status == lp.STATUS_ENVELOPE:
        message = (f"left the envelope at t = {steps * dt:.3f} s: "
                   f"{envelope_violation(z[:lp.N_PLANT], run.envelope)}")
        z_at, t_at = None, steps * dt
        inside_now = False
    else:
        what, t_stop, z_is_at_stop = _nonfinite_quantity(run, steps, z, out_t, out_d)
        message = f"non-finite value at t = {t_stop:.3f} s: {what}"
        t_at = steps * dt if z_is_at_stop else (steps - 1) * dt
        inside_now = bool(np.all(np.isfinite(z))) and \
            int(envelope_check(z[:lp.N_PLANT], env)) == CODE_INSIDE
        z_at = z
    if inside_now:
        return message, (t_at, z_at[:lp.N_PLANT].copy())
    n_prev = int(round(t_at / dt)) - 1
    if n_prev < 0:
        return message, None
    z_prev = _state_at(run, n_prev)
    return message, (n_prev * dt, z_prev[:lp.N_PLANT].copy())
