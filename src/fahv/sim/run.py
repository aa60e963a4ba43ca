"""``simulate(vehicle, controller, scenario)``: one closed-loop run, compiled end to end.

The Python layer assembles each block's arrays (truth model, sensors, actuators, gust, references,
the controller's own), checks the step size, and wraps the output of the compiled loop
(:mod:`fahv.sim.loop`) in a :class:`~fahv.sim.results.SimulationResult`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Mapping

import numpy as np

from fahv.config import ConfigError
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
from fahv.vehicle.envelope import Envelope, envelope_violation
from fahv.vehicle.eom import STATE_NAMES
from fahv.vehicle.parameters import I_RHO0, VehicleParameters, default_parameters, load_parameters
from fahv.vehicle.sensors import N_SENSORS, true_signals
from fahv.vehicle.trim import trim_level
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

__all__ = ["simulate", "prepare", "run_prepared", "PreparedRun", "truth_parameters",
           "resolve_inputs", "as_controller_block"]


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
    Scenario)."""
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
    for k, v in (initial_offset or {}).items():
        if k not in STATE_NAMES:
            raise ConfigError(f"unknown initial-state offset {k!r}; allowed: {list(STATE_NAMES)}")
        x0[STATE_NAMES.index(k)] += float(v)
    return x0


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
    block = as_controller_block(controller, theta0)
    prof = load_profile(profile if profile is not None else scenario.profile)
    prof = prof.with_overrides(scenario.profile_overrides)
    requirements = requirements or default_requirements()
    envelope = envelope or Envelope()
    truth = truth if truth is not None else truth_parameters(vehicle, scenario)
    p_truth = truth.to_array()
    p_truth[I_RHO0] *= prof.atmosphere.density_scale
    dt = scenario.dt
    x0 = _initial_state(scenario, initial_offset)
    trim = trim_level(x0[0], x0[1], vehicle)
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
    """Integrate a :class:`PreparedRun` and wrap the result."""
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
    if status == lp.STATUS_ENVELOPE:
        message = (f"left the envelope at t = {steps * sc.dt:.3f} s: "
                   f"{envelope_violation(z[:lp.N_PLANT], run.envelope)}")
    elif status == lp.STATUS_NONFINITE:
        message = f"non-finite value at t = {steps * sc.dt:.3f} s (last finite state kept)"
    return SimulationResult.from_arrays(
        t=out_t[:n_written], states=out_z[:n_written], diagnostics=out_d[:n_written],
        metrics_raw=metrics, status=status, steps_done=steps, message=message,
        final_state=z, wall_time=wall, run=run)
