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
           "resolve_inputs", "as_controller_block", "actuator_parameters",
           "closed_loop_state_names", "weight_names", "WEIGHT_GROUPS", "load_run",
           "saved_run_from_record", "SavedRun", "RunRecordWarning", "VERSION_KEYS"]

#: Names of the groups of adaptive weights of the shipped controller blocks, in the order of
#: their ``theta_sizes`` (a block of its own may declare ``weight_groups``).
WEIGHT_GROUPS = {"FuzzyBacksteppingController": ("V", "gamma", "alpha", "q"),
                 "RobustController": ("V", "gamma", "q")}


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
    initial_offset : dict
        The offsets added to the scenario's initial plant state (state name -> offset).
    record_weights : bool
        Whether the adaptive weights are among the stored states (:func:`weight_names`).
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
    initial_offset: dict = dataclasses.field(default_factory=dict)
    record_weights: bool = False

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


def _start_state(scenario, vehicle, p_truth) -> tuple[np.ndarray, np.ndarray | None]:
    """The scenario's initial plant state and, for a trim start, the trim inputs ``[phi,
    delta_e]`` (None for explicit values: the inputs come from the nominal trim at x0)."""
    s0 = scenario.initial_state
    if s0.trim == "off":
        return s0.as_array(), None
    model = vehicle if s0.trim == "vehicle" else p_truth
    what = (f"parameter set {vehicle.name!r} ({vehicle.source})" if s0.trim == "vehicle"
            else f"the truth model (uncertainty {scenario.uncertainty!r})")
    try:
        tr = trim_level(s0.V, s0.h, model)
    except TrimError as exc:
        raise ConfigError(
            f"key 'initial_state.trim' = {s0.trim!r}: no level trim of {what} at "
            f"initial_state.V = {s0.V:g} ft/s, initial_state.h = {s0.h:g} ft: {exc}") from None
    return tr.x.copy(), np.array([tr.phi, tr.delta_e])


def _initial_state(scenario, initial_offset, x0=None) -> np.ndarray:
    x0 = scenario.initial_state.as_array() if x0 is None else np.array(x0, dtype=float)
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


def actuator_parameters(profile: RealismProfile, vehicle: VehicleParameters,
                        envelope: Envelope | None = None) -> np.ndarray:
    """The actuator block's parameters of a run (in the order of
    :data:`fahv.vehicle.actuators.ACTUATOR_PARAMETER_NAMES`).

    Parameters
    ----------
    profile : RealismProfile
        The profile whose elevator and fuel dynamics the block flies.
    vehicle : VehicleParameters
        The controller's model; its ``k_ec`` intersects the elevator limits with the canard's.
    envelope : Envelope, optional
        The position limits (default :class:`~fahv.vehicle.envelope.Envelope`).
    """
    from fahv.control.fuzzy_backstepping import controller_limits
    envelope = envelope or Envelope()
    return profile.actuators.parameter_array((envelope.phi_act_min, envelope.phi_act_max),
                                             controller_limits(envelope, vehicle.k_ec))


def prepare(vehicle: VehicleParameters | str | None = None,
            controller: ControllerBlock | ControllerSettings | str | None = None,
            scenario: Scenario | str | None = None, *, profile: RealismProfile | str | None = None,
            envelope: Envelope | None = None, truth: VehicleParameters | None = None,
            initial_offset: Mapping[str, float] | None = None,
            theta0: tuple[np.ndarray, ...] | None = None,
            requirements: Requirements | None = None, noise_key: tuple[int, int] | None = None,
            check_step: bool = True, record_weights: bool = False) -> PreparedRun:
    """Assemble the arrays of one run (used by :func:`simulate` and the batch runner).

    The arguments are those of :func:`simulate`; ``noise_key`` is the ``(seed, run)`` key of the
    noise (default ``(scenario.seed, 0)``) and ``check_step`` runs the step-size check.
    """
    if not isinstance(record_weights, bool):
        raise ConfigError(f"record_weights must be True or False, got {show(record_weights)}")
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
    block = block.for_profile(prof)
    if not isinstance(block, ControllerBlock):
        raise ConfigError(f"for_profile of the controller must return a ControllerBlock, got "
                          f"{type(block).__name__}")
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
    x_start, u_trim = _start_state(scenario, vehicle, p_truth)
    x0 = _initial_state(scenario, initial_offset, x_start)
    _check_against_envelope(x0, scenario, envelope)
    if u_trim is None:
        trim = _trim(x0, vehicle, scenario)
        u0 = np.array([trim.phi, trim.delta_e])
    else:    # a trim start: offsets perturb the trimmed state, the inputs stay at the trim
        u0 = u_trim

    ps = prof.sensors.parameter_array(dt)
    max_delay = prof.sensors.max_delay_steps(dt)
    pa = actuator_parameters(prof, vehicle, envelope)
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
    if record_weights:
        names = weight_names(block, arrays.x0.size - n_stored)
        sel = np.concatenate([sel, lp.Z_CTRL + n_stored + np.arange(len(names))])
        state_columns += names
    diag_columns = lp.LOOP_DIAG_NAMES + tuple(block.diag_names)
    scenario.check_history_size(sel.size + len(diag_columns))
    return PreparedRun(z0=z0, p_truth=p_truth, blocks=(ps, pa, pg, pr, pl), key=key,
                       ctrl=(arrays.params, arrays.data), env=envelope.to_array(),
                       loop=lp.compile_loop(block.kernel), vehicle=vehicle, truth=truth,
                       controller=block, scenario=scenario, profile=prof, envelope=envelope,
                       requirements=requirements, state_sel=sel.astype(np.int64),
                       state_columns=state_columns, diag_columns=diag_columns,
                       initial_offset={str(k): float(v) for k, v in (initial_offset or {}).items()},
                       record_weights=record_weights)


def weight_names(block: ControllerBlock, n: int | None = None) -> tuple[str, ...]:
    """Names of a controller's adaptive weights (its states after ``stored_states``).

    ``theta_<group>[i]`` for the groups of :data:`WEIGHT_GROUPS` (or the block's own
    ``weight_groups``) sized by the block's ``theta_sizes`` (set by its ``build``); for a block
    without them, ``<name> state <i>``.

    Parameters
    ----------
    block : ControllerBlock
        A built controller block.
    n : int, optional
        How many states follow the stored ones (checked against ``theta_sizes``).

    Returns
    -------
    tuple of str
    """
    sizes = getattr(block, "theta_sizes", None)
    groups = getattr(block, "weight_groups", None) or WEIGHT_GROUPS.get(type(block).__name__)
    if sizes is not None and (n is None or sum(sizes) == n):
        if groups is None or len(groups) != len(sizes):
            groups = tuple(str(k) for k in range(len(sizes)))
        return tuple(f"theta_{g}[{i}]" for g, m in zip(groups, sizes) for i in range(m))
    return tuple(f"{block.name} state {i}" for i in range(n or 0))


def simulate(vehicle: VehicleParameters | str | None = None,
             controller: ControllerBlock | ControllerSettings | str | None = None,
             scenario: Scenario | str | None = None, *, profile: RealismProfile | str | None = None,
             envelope: Envelope | None = None, truth: VehicleParameters | None = None,
             initial_offset: Mapping[str, float] | None = None,
             theta0: tuple[np.ndarray, ...] | None = None,
             requirements: Requirements | None = None,
             record_weights: bool = False) -> SimulationResult:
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
    record_weights : bool
        Also store the time histories of the controller's adaptive weights, as signals
        ``theta_V[0]``, ..., ``theta_q[M3-1]`` (:func:`weight_names`; see
        :meth:`SimulationResult.weights`). Off by default: 54 more signals for the paper's
        controller with its default premises.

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
                  initial_offset=initial_offset, theta0=theta0, requirements=requirements,
                  record_weights=record_weights)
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


# ---------------------------------------------------------------------------------------------
# Re-running a saved run from its record (run.json)
# ---------------------------------------------------------------------------------------------

class RunRecordWarning(UserWarning):
    """A saved run is re-run in an environment that may not reproduce it bit for bit (other
    versions of fahv, numpy, numba, scipy, Python or another platform)."""


#: Environment entries of ``run.json`` compared when a run is re-run.
VERSION_KEYS = ("fahv", "numpy", "numba", "scipy", "python", "platform")
_FUZZY_CLASS = "fahv.control.fuzzy_backstepping.FuzzyBacksteppingController"
_ROBUST_CLASS = "fahv.control.robust.RobustController"


def _record_path(path) -> "Path":
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        p = p / "run.json"
    elif p.suffix in (".parquet", ".csv", ".mat"):
        p = p.with_suffix(".json")
    return p


def _vehicle_from_record(entry: Mapping, what: str) -> VehicleParameters:
    values = dict(entry.get("values") or {})
    if not values:
        raise ConfigError(f"the run record has no {what} parameter values")
    k_ec = values.pop("k_ec", math.nan)
    return VehicleParameters(values=values, name=str(entry.get("name", "custom")),
                             provenance=dict(entry.get("provenance") or {}),
                             source=str(entry.get("source", "<run record>")), k_ec=k_ec)


def _requirements_from_record(entry: Mapping) -> Requirements:
    from fahv.sim.requirements import Requirement, load_requirements

    if "items" not in entry:     # a record written before the requirements were stored in full
        src = entry.get("source", "")
        return default_requirements() if src in ("", "requirements.toml") \
            else load_requirements(src)
    items = tuple(Requirement(**dict(d)) for d in entry["items"])
    return Requirements(name=entry["name"], description=entry.get("description", ""),
                        final_window=entry["final_window"],
                        oscillation_cutoff=entry["oscillation_cutoff"], items=items,
                        source=entry.get("source", ""))


def _controller_from_record(cfg: Mapping, controller):
    """The controller block of a record (and whether the stored theta0 is passed to it)."""
    from fahv.config import from_mapping

    cls = cfg.get("controller_class", "")
    desc = dict(cfg.get("controller") or {})
    if controller is not None:
        return controller, cls in ("", _FUZZY_CLASS) and not isinstance(controller,
                                                                         ControllerBlock)
    if cls == _ROBUST_CLASS or (not cls and "robust" in str(desc.get("controller", ""))):
        from fahv.control.robust import RobustController
        from fahv.control.robust_settings import RobustSettings

        desc.pop("controller", None)
        return RobustController(from_mapping(RobustSettings, desc)), False
    if cls in ("", _FUZZY_CLASS):
        return from_mapping(ControllerSettings, desc), True
    raise ConfigError(f"the run was flown by the controller block {cls!r}, which cannot be rebuilt "
                      "from its record; pass the block: load_run(path, controller=block)")


@dataclasses.dataclass(frozen=True)
class SavedRun:
    """A saved run read back from its record ``run.json`` (:func:`load_run`).

    Attributes
    ----------
    path : Path
        The record.
    record : dict
        Its content (status, measures, units, versions, parameter hash, configuration).
    vehicle, truth : VehicleParameters
        The nominal and the truth-model parameter sets.
    controller : ControllerSettings or ControllerBlock
        The controller (its settings for the shipped controllers).
    scenario : Scenario
    profile : RealismProfile
    envelope : Envelope
    requirements : Requirements
    theta0 : tuple of ndarray or None
        The initial adaptive weights of the paper's controller (None for other blocks).
    noise_key : tuple of int
    initial_offset : dict
    record_weights : bool
    """

    path: Any
    record: dict
    vehicle: VehicleParameters
    truth: VehicleParameters
    controller: Any
    scenario: Scenario
    profile: RealismProfile
    envelope: Envelope
    requirements: Requirements
    theta0: tuple | None
    noise_key: tuple
    initial_offset: dict
    record_weights: bool

    def prepare(self, *, record_weights: bool | None = None) -> PreparedRun:
        """The prepared run, checked against the record (initial state, weights).

        Parameters
        ----------
        record_weights : bool, optional
            Override the record's choice of storing the adaptive weights (more signals; the
            saved ones are unchanged).

        Raises
        ------
        ConfigError
            When the prepared run does not start where the record says (the trim or the weights
            came out different: the re-run would not be the saved run).
        """
        rw = self.record_weights if record_weights is None else record_weights
        run = prepare(self.vehicle, self.controller, self.scenario, profile=self.profile,
                      envelope=self.envelope, truth=self.truth,
                      initial_offset=self.initial_offset or None, theta0=self.theta0,
                      requirements=self.requirements, noise_key=self.noise_key,
                      record_weights=rw)
        cfg = self.record["config"]
        x_saved = cfg.get("initial_plant_state")
        if x_saved is not None and not np.array_equal(np.asarray(x_saved, float),
                                                      run.z0[:lp.N_PLANT]):
            raise ConfigError(
                f"{self.path}: the re-run does not start at the saved initial state "
                f"{x_saved} (got {run.z0[:lp.N_PLANT].tolist()}): a trim start computed "
                "differently in this environment")
        return run

    def rerun(self, *, record_weights: bool | None = None) -> SimulationResult:
        """Simulate the run again (bit-identical to the saved one in the same environment).

        Parameters
        ----------
        record_weights : bool, optional
            As for :meth:`prepare`.

        Returns
        -------
        SimulationResult
        """
        return run_prepared(self.prepare(record_weights=record_weights))

    def time_histories(self):
        """The saved time histories beside the record, as a DataFrame with a column ``t``.

        Read from ``<stem>.parquet``, else ``<stem>.mat``, else ``<stem>.csv`` (the first that
        exists); None when none was saved.

        Returns
        -------
        pandas.DataFrame or None
        """
        import pandas as pd

        stem = self.path.with_suffix("")
        if stem.with_suffix(".parquet").is_file():
            return pd.read_parquet(stem.with_suffix(".parquet"))
        if stem.with_suffix(".mat").is_file():
            from scipy.io import loadmat

            from fahv.sim.results import MAT_STRUCT

            s = loadmat(stem.with_suffix(".mat"), simplify_cells=True)[MAT_STRUCT]
            cols = ["t"] + list(self.record.get("units", {}))[1:]
            data = {}
            for c in cols:
                if c in s:
                    data[c] = np.asarray(s[c], float).reshape(-1)
                else:   # a weight theta_X[i]: column i of the matrix theta_X
                    g, i = c[:-1].split("[")
                    data[c] = np.asarray(s[g], float).reshape(len(s["t"]), -1)[:, int(i)]
            return pd.DataFrame(data)
        if stem.with_suffix(".csv").is_file():
            # pandas >= 3 parses floats round-trip by default (and deprecates the option)
            exact = {} if int(pd.__version__.split(".")[0]) >= 3 else \
                {"float_precision": "round_trip"}
            return pd.read_csv(stem.with_suffix(".csv"), **exact)
        return None

    def differences(self, result: SimulationResult) -> list[str]:
        """What of a re-run is not bit for bit the saved run (empty: identical).

        Compares every saved signal (:meth:`time_histories`, NaN equal to NaN) and every
        measure of the record except ``wall_time``.

        Parameters
        ----------
        result : SimulationResult
            The re-run.

        Returns
        -------
        list of str
            One line per signal or measure that differs (or is missing).
        """
        from fahv.sim.results import jsonable

        out = []
        saved = self.time_histories()
        if saved is not None:
            new = result.to_dataframe().reset_index()
            for c in saved.columns:
                if c not in new.columns:
                    out.append(f"signal {c}: not in the re-run")
                    continue
                a = saved[c].to_numpy(dtype=float)
                b = new[c].to_numpy(dtype=float)
                if a.shape != b.shape:
                    out.append(f"signal {c}: {a.size} samples saved, {b.size} re-run")
                    continue
                same = (a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))
                if not same.all():
                    k = int(np.flatnonzero(~same)[0])
                    out.append(f"signal {c}: differs from t = {new['t'].iloc[k]:g} s "
                               f"({a[k]!r} saved, {b[k]!r} re-run)")
        old_m = self.record.get("metrics", {})
        new_m = jsonable(result.metrics)
        for k, v in old_m.items():
            if k != "wall_time" and new_m.get(k) != v:
                out.append(f"measure {k}: {v!r} saved, {new_m.get(k)!r} re-run")
        return out


def load_run(path, *, controller: ControllerBlock | None = None,
             strict: bool = False) -> SavedRun:
    """Read a saved run (its ``run.json``) to re-run it bit-identically.

    >>> saved = load_run("out/run.json")          # or the folder, or out/run.parquet
    >>> r = saved.rerun()                         # the same run, simulated again
    >>> saved.differences(r)                      # [] : every saved signal and measure equal
    []

    Parameters
    ----------
    path : str or Path
        The record, the folder holding ``run.json``, or a time-history file beside it.
    controller : ControllerBlock, optional
        The block that flew the run, when it is neither the paper's controller nor a shipped
        block (those are rebuilt from the record).
    strict : bool
        Refuse (rather than warn about) a record written by other versions or another platform.

    Returns
    -------
    SavedRun

    Raises
    ------
    ConfigError
        When the file is missing or not a run record, when the vehicle or truth parameter
        values do not match their SHA-256 in the record (edited or corrupt), or (``strict``)
        when the versions differ.

    Warns
    -----
    RunRecordWarning
        When the record's versions (fahv, numpy, numba, scipy, Python, platform) differ from
        this environment: the re-run may then differ in the last bits.
    """
    import json

    p = _record_path(path)
    try:
        record = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"run record not found: {p}") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ConfigError(f"{p}: not a readable run record ({exc})") from None
    return saved_run_from_record(record, p, controller=controller, strict=strict)


def saved_run_from_record(record: dict, path=None, *, controller: ControllerBlock | None = None,
                          strict: bool = False) -> SavedRun:
    """A :class:`SavedRun` from the content of a run record (``SimulationResult.summary()``).

    Parameters
    ----------
    record : dict
        The record, as :func:`load_run` reads it from ``run.json``.
    path : path, optional
        Where it came from (for messages and :meth:`SavedRun.time_histories`).
    controller : ControllerBlock, optional
        As for :func:`load_run`.
    strict : bool
        As for :func:`load_run`.

    Returns
    -------
    SavedRun
    """
    import warnings
    from pathlib import Path

    from fahv.config import from_mapping
    from fahv.sim.profiles import RealismProfile
    from fahv.sim.results import environment_versions, vehicle_values_sha256

    p = Path(path) if path is not None else Path("<run record>")
    if not isinstance(record, dict) or not isinstance(record.get("config"), dict) \
            or "scenario" not in record["config"]:
        raise ConfigError(f"{p}: not a run record of fahv (no 'config' with a scenario); "
                          "give the run.json a saved run wrote")
    cfg = record["config"]
    vehicle = _vehicle_from_record(cfg.get("vehicle", {}), "vehicle")
    want = record.get("vehicle_values_sha256")
    got = vehicle_values_sha256(vehicle.as_dict())
    if want is not None and want != got:
        raise ConfigError(f"{p}: the vehicle parameter values do not match the record's "
                          f"vehicle_values_sha256 ({want[:12]}... recorded, {got[:12]}... of the "
                          "values): the record was edited or is corrupt")
    t_entry = cfg.get("truth", {})
    if "values" in t_entry:
        truth = _vehicle_from_record(t_entry, "truth")
        truth = dataclasses.replace(truth, perturbation=dict(t_entry.get("perturbation") or {}))
        t_want, t_got = t_entry.get("values_sha256"), vehicle_values_sha256(truth.as_dict())
        if t_want is not None and t_want != t_got:
            raise ConfigError(f"{p}: the truth-model parameter values do not match the record's "
                              "truth.values_sha256: the record was edited or is corrupt")
    else:
        truth = apply_perturbation(vehicle, t_entry.get("perturbation") or {})
    versions = record.get("versions") or {}
    here = environment_versions()
    changed = [f"{k} {versions.get(k)!s} -> {here[k]}" for k in VERSION_KEYS
               if versions.get(k) != here[k]]
    if changed:
        text = (f"{p} was written with other versions ({'; '.join(changed)}): the re-run may "
                "differ from the saved run in the last bits")
        if strict:
            raise ConfigError(text)
        warnings.warn(text, RunRecordWarning, stacklevel=2)
    block, pass_theta0 = _controller_from_record(cfg, controller)
    theta0 = None
    if pass_theta0 and cfg.get("theta0") is not None:
        theta0 = tuple(np.asarray(a, dtype=float) for a in cfg["theta0"])
    return SavedRun(
        path=p, record=record, vehicle=vehicle, truth=truth, controller=block,
        scenario=from_mapping(Scenario, cfg["scenario"]),
        profile=from_mapping(RealismProfile, cfg["profile"]),
        envelope=Envelope(**cfg["envelope"]),
        requirements=_requirements_from_record(cfg.get("requirements", {})),
        theta0=theta0, noise_key=tuple(int(k) for k in cfg.get("noise_key", (0, 0))),
        initial_offset=dict(cfg.get("initial_offset") or {}),
        record_weights=bool(cfg.get("record_weights", False)))
