"""``simulate(vehicle, controller, scenario)``: one closed-loop run, compiled end to end.

The Python layer only assembles arrays (parameters, configuration, initial state) and wraps the
output of :func:`fahv.sim.closed_loop.integrate` in a :class:`~fahv.sim.results.SimulationResult`.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Mapping

import numpy as np

from fahv.config import ConfigError
from fahv.control.settings import ControllerSettings, TYPE_REDUCTION_METHODS, load_controller
from fahv.fuzzy.kernels import (METHOD_EIASC, METHOD_EKM, METHOD_EXACT, METHOD_KM, METHOD_NIE_TAN,
                                METHOD_WU_MENDEL)
from fahv.sim import closed_loop as cl
from fahv.sim.results import SimulationResult
from fahv.sim.scenario import Scenario, load_scenario, paper_scenario
from fahv.vehicle.envelope import Envelope, envelope_violation
from fahv.vehicle.parameters import VehicleParameters, default_parameters, load_parameters
from fahv.vehicle.trim import trim_level
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

__all__ = ["simulate", "prepare", "PreparedRun", "truth_parameters"]

_METHODS = {"exact": METHOD_EXACT, "km": METHOD_KM, "ekm": METHOD_EKM, "eiasc": METHOD_EIASC,
            "nie-tan": METHOD_NIE_TAN, "wu-mendel": METHOD_WU_MENDEL}
assert set(_METHODS) == set(TYPE_REDUCTION_METHODS)


@dataclasses.dataclass(frozen=True)
class PreparedRun:
    """Everything the compiled loop needs for one run (arrays), plus the objects they came from."""

    z0: np.ndarray
    p_truth: np.ndarray
    p_nom: np.ndarray
    c: np.ndarray
    fz: tuple
    env: np.ndarray
    vehicle: VehicleParameters
    truth: VehicleParameters
    controller: ControllerSettings
    scenario: Scenario
    envelope: Envelope
    theta_sizes: tuple[int, int, int, int]


def resolve_inputs(vehicle, controller, scenario):
    """Defaults and names/paths turned into (VehicleParameters, ControllerSettings, Scenario)."""
    if vehicle is None:
        vehicle = default_parameters()
    elif not isinstance(vehicle, VehicleParameters):
        vehicle = load_parameters(vehicle)
    if controller is None:
        controller = load_controller("default")
    elif not isinstance(controller, ControllerSettings):
        controller = load_controller(controller)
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


def premise_arrays(controller: ControllerSettings) -> tuple:
    """Packed fuzzy premises ``(kinds2, mf2, rules2, kinds3, mf3, rules3)`` for the compiled loop.

    The [V, alpha_hat] grid serves the V, gamma and alpha channels, the [V, alpha_hat, gamma_hat]
    grid the q channel (SPEC 4.1).
    """
    from fahv.fuzzy.system import grid_system

    fz = controller.fuzzy
    two = grid_system([fz.V_range, fz.alpha_range], n_sets=fz.n_sets, width=fz.width,
                      sigma_ratio=fz.sigma_ratio)
    three = grid_system([fz.V_range, fz.alpha_range, fz.gamma_range], n_sets=fz.n_sets,
                        width=fz.width, sigma_ratio=fz.sigma_ratio)
    return (*two.packed(), *three.packed())


def config_array(controller: ControllerSettings, scenario: Scenario, envelope: Envelope,
                 k_ec: float) -> np.ndarray:
    """The configuration array ``c`` of :data:`fahv.sim.closed_loop.CONFIG_NAMES`."""
    g, r, a, f = controller.gains, controller.robust, controller.adaptation, controller.filters
    # elevator limits intersected with the canard's through delta_c = k_ec delta_e
    de_lo, de_hi = envelope.delta_e_min, envelope.delta_e_max
    if k_ec != 0.0:
        dc_lo, dc_hi = sorted((envelope.delta_c_min / k_ec, envelope.delta_c_max / k_ec))
        de_lo, de_hi = max(de_lo, dc_lo), min(de_hi, dc_hi)
    x0 = scenario.initial_state
    values = {
        "mode_residual": 1.0 if controller.mode == "residual" else 0.0,
        "quasi_static": 1.0 if controller.quasi_static_bending else 0.0,
        "passes": float(controller.fixed_point_passes),
        "method": float(_METHODS[controller.fuzzy.type_reduction]),
        "k_o": g.k_o, "k_V": g.k_V, "k_h": g.k_h, "k_gamma": g.k_gamma, "k_alpha": g.k_alpha,
        "k_q": g.k_q, "kappa": g.kappa,
        "eb_V": r.eb_V, "eb_gamma": r.eb_gamma, "eb_alpha": r.eb_alpha, "eb_q": r.eb_q,
        "V_bar": r.V_bar,
        "beta_V": a.beta_V, "beta_gamma": a.beta_gamma, "beta_alpha": a.beta_alpha,
        "beta_q": a.beta_q,
        "sigma_V": a.sigma_V, "sigma_gamma": a.sigma_gamma, "sigma_alpha": a.sigma_alpha,
        "sigma_q": a.sigma_q,
        "prior_V": a.theta_prior_V, "prior_gamma": a.theta_prior_gamma,
        "prior_alpha": a.theta_prior_alpha, "prior_q": a.theta_prior_q,
        "hdot_true": 1.0 if f.hdot_source == "true" else 0.0,
        "hdot_omega": f.hdot_omega, "hdot_zeta": f.hdot_zeta,
        "gamma_omega": f.gamma_omega, "gamma_zeta": f.gamma_zeta,
        "alpha_omega": f.alpha_omega, "alpha_zeta": f.alpha_zeta,
        "q_omega": f.q_omega, "q_zeta": f.q_zeta,
        "phi_min": envelope.phi_act_min, "phi_max": envelope.phi_act_max,
        "de_min": de_lo, "de_max": de_hi,
        "V_cmd0": x0.V, "V_step": scenario.commands.V_step,
        "h_cmd0": x0.h, "h_step": scenario.commands.h_step, "t_step": scenario.commands.t_step,
        "pre_V_omega": scenario.prefilters.V_omega, "pre_V_zeta": scenario.prefilters.V_zeta,
        "pre_h_omega": scenario.prefilters.h_omega, "pre_h_zeta": scenario.prefilters.h_zeta,
        "t_settle": scenario.settle_time,
    }
    assert set(values) == set(cl.CONFIG_NAMES)
    return np.array([values[n] for n in cl.CONFIG_NAMES], dtype=float)


def prepare(vehicle: VehicleParameters | str | None = None,
            controller: ControllerSettings | str | None = None,
            scenario: Scenario | str | None = None, *, envelope: Envelope | None = None,
            truth: VehicleParameters | None = None,
            initial_offset: Mapping[str, float] | None = None,
            theta0: tuple[np.ndarray, ...] | None = None) -> PreparedRun:
    """Assemble the arrays of one run (used by :func:`simulate` and the batch runner).

    ``truth`` overrides the truth model derived from the scenario's uncertainty; ``initial_offset``
    adds offsets to named plant initial states; ``theta0`` replaces the seeded initial weights.
    """
    vehicle, controller, scenario = resolve_inputs(vehicle, controller, scenario)
    envelope = envelope or Envelope()
    truth = truth if truth is not None else truth_parameters(vehicle, scenario)
    p_nom = vehicle.to_array()
    p_truth = truth.to_array()
    fz = premise_arrays(controller)
    sizes = (fz[2].shape[0],) * 3 + (fz[5].shape[0],)
    c = config_array(controller, scenario, envelope, vehicle.k_ec)

    x0 = scenario.initial_state.as_array()
    if initial_offset:
        from fahv.vehicle.eom import STATE_NAMES
        for k, v in initial_offset.items():
            if k not in STATE_NAMES:
                raise ConfigError(f"unknown initial-state offset {k!r}; allowed: {list(STATE_NAMES)}")
            x0[STATE_NAMES.index(k)] += float(v)
    th = theta0 if theta0 is not None else controller.theta0(scenario.seed, sizes)
    for k, (arr, n) in enumerate(zip(th, sizes)):
        if np.shape(arr) != (n,):
            raise ConfigError(f"theta0[{k}] must have shape ({n},), got {np.shape(arr)}")
    z0 = np.zeros(cl.Z_THETA + sum(sizes))
    z0[: cl.N_PLANT] = x0
    z0[cl.Z_VD] = x0[0]
    z0[cl.Z_HD] = x0[1]
    z0[cl.Z_HF] = x0[1]
    # initial estimates: the nominal model's level trim at the initial V and h (SPEC 4.2)
    trim = trim_level(x0[0], x0[1], vehicle)
    z0[cl.Z_GAMMA_HAT] = 0.0
    z0[cl.Z_ALPHA_HAT] = trim.alpha
    z0[cl.Z_THETA:] = np.concatenate([np.asarray(a, dtype=float) for a in th])
    cl.init_command_filters(z0, p_truth, p_nom, c, fz)
    return PreparedRun(z0=z0, p_truth=p_truth, p_nom=p_nom, c=c, fz=fz, env=envelope.to_array(),
                       vehicle=vehicle, truth=truth, controller=controller, scenario=scenario,
                       envelope=envelope, theta_sizes=sizes)


def simulate(vehicle: VehicleParameters | str | None = None,
             controller: ControllerSettings | str | None = None,
             scenario: Scenario | str | None = None, *, envelope: Envelope | None = None,
             truth: VehicleParameters | None = None,
             initial_offset: Mapping[str, float] | None = None,
             theta0: tuple[np.ndarray, ...] | None = None) -> SimulationResult:
    """Simulate the closed loop: the FAHV flown by the adaptive IT2 fuzzy output-feedback controller.

    Parameters
    ----------
    vehicle : VehicleParameters or path, optional
        Nominal parameter set (default: the shipped set). The controller always uses it.
    controller : ControllerSettings, preset name or path, optional
        Default: the ``default`` preset.
    scenario : Scenario, ``"paper"`` or path, optional
        Default: the paper scenario (SPEC 5).
    envelope : Envelope, optional
        Flight envelope and actuator limits (default SPEC 2.4).
    truth : VehicleParameters, optional
        Truth-model parameters; default: ``vehicle`` perturbed by the scenario's uncertainty.
    initial_offset : mapping, optional
        Offsets added to named plant initial states (e.g. ``{"alpha": 0.001}``).
    theta0 : tuple of 4 arrays, optional
        Initial adaptive weights (V, gamma, alpha, q); default drawn from the scenario's seed.

    Returns
    -------
    SimulationResult
        Time histories, measures, status and the full configuration. A run that leaves the
        envelope or goes non-finite stops early; the result keeps everything computed up to then
        and its ``status``/``message`` say which bound, when, and the last finite state.
    """
    run = prepare(vehicle, controller, scenario, envelope=envelope, truth=truth,
                  initial_offset=initial_offset, theta0=theta0)
    return run_prepared(run)


def run_prepared(run: PreparedRun) -> SimulationResult:
    """Integrate a :class:`PreparedRun` and wrap the result."""
    sc = run.scenario
    n_steps, decim = sc.n_steps, sc.decimation
    n_out = n_steps // decim + 2
    sel = np.arange(cl.Z_THETA, dtype=np.int64)
    out_t = np.full(n_out, np.nan)
    out_z = np.full((n_out, sel.size), np.nan)
    out_d = np.full((n_out, cl.N_DIAG), np.nan)
    metrics = np.zeros(cl.N_METRICS)
    z = run.z0.copy()
    t0 = time.perf_counter()
    status, steps, n_written, code = cl.integrate(z, sc.dt, n_steps, decim, run.p_truth, run.p_nom,
                                                  run.c, run.fz, run.env, out_t, out_z, out_d,
                                                  sel, metrics)
    wall = time.perf_counter() - t0
    message = ""
    if status == cl.STATUS_ENVELOPE:
        message = (f"left the envelope at t = {steps * sc.dt:.3f} s: "
                   f"{envelope_violation(z[:cl.N_PLANT], run.envelope)}")
    elif status == cl.STATUS_NONFINITE:
        message = f"non-finite value at t = {steps * sc.dt:.3f} s (last finite state kept)"
    return SimulationResult.from_arrays(
        t=out_t[:n_written], states=out_z[:n_written], diagnostics=out_d[:n_written],
        metrics_raw=metrics, status=status, steps_done=steps, message=message,
        final_state=z, wall_time=wall, run=run)
