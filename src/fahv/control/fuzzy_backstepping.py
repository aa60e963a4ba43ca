"""The paper's controller as a flight-computer block: observer-based adaptive IT2 fuzzy backstepping.

Measurements V, h, q; an altitude-rate differentiator on h (or an inertial hdot channel); the
reduced-order fuzzy observer (27)-(28) for gamma_hat and alpha_hat; the altitude loop (35)-(40) with
command filters; the velocity law (42); the adaptive laws (37), (39), (41), (43). The settings are
:class:`fahv.control.settings.ControllerSettings` (presets ``default``, ``full-scaled``, ``paper``,
``nominal-backstepping``). Controller state ``xc`` (:data:`STATE_NAMES`), then the adaptive weights
theta_V, theta_gamma, theta_alpha (M2 each) and theta_q (M3).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fahv.config import to_mapping
from fahv.control.adaptive import adaptive_law, weight_norm
from fahv.control.backstepping import (alpha_virtual, elevator_law, gamma_virtual, q_virtual,
                                       velocity_law)
from fahv.control.base import ControllerArrays, ControllerBlock
from fahv.control.filters import second_order_filter
from fahv.control.model import (control_gains_at, dynamic_pressure_area, model_coefficients,
                                model_from_coefficients)
from fahv.control.observer import observer_derivatives
from fahv.control.references import R_HD, R_HDOT_D, R_VD, R_VDOT_D
from fahv.fuzzy.kernels import (is_grid_extension, it2_fire_extended, it2_output,
                                it2_reduce_fired, it2_work_rows, it2_work_size)
from fahv.fuzzy.shared import it2_output_shared3
from fahv.fuzzy.system import method_code
from fahv.vehicle.actuators import clip
from fahv.vehicle.sensors import S_H, S_HDOT, S_Q, S_V

__all__ = ["FuzzyBacksteppingController", "fuzzy_backstepping_step", "premise_grids", "STATE_NAMES",
           "DIAG_NAMES"]

STATE_NAMES = ("h_f", "hdot_f", "gamma_hat", "alpha_hat", "gamma_c", "gammadot_c", "alpha_c",
               "alphadot_c", "q_c", "qdot_c")
(C_HF, C_HDOT_F, C_GAMMA_HAT, C_ALPHA_HAT, C_GAMMA_C, C_GAMMADOT_C, C_ALPHA_C, C_ALPHADOT_C,
 C_Q_C, C_QDOT_C) = range(10)
C_THETA = 10

DIAG_NAMES = (
    "hdot_est", "gamma_d", "alpha_d", "q_d", "e_gamma", "e_alpha", "e_q",
    "F_hat_V", "F_hat_gamma", "F_hat_alpha", "F_hat_q",
    "fuzzy_V", "fuzzy_gamma", "fuzzy_alpha", "fuzzy_q", "g_V", "g_gamma", "g_q",
    "theta_norm_V", "theta_norm_gamma", "theta_norm_alpha", "theta_norm_q",
    "eta1_qs", "eta2_qs", "eta3_qs",
)
(D_HDOT_EST, D_GAMMA_D, D_ALPHA_D, D_Q_D, D_E_GAMMA, D_E_ALPHA, D_E_Q,
 D_F_HAT_V, D_F_HAT_GAMMA, D_F_HAT_ALPHA, D_F_HAT_Q,
 D_FUZZY_V, D_FUZZY_GAMMA, D_FUZZY_ALPHA, D_FUZZY_Q, D_G_V, D_G_GAMMA, D_G_Q,
 D_THETA_NORM_V, D_THETA_NORM_GAMMA, D_THETA_NORM_ALPHA, D_THETA_NORM_Q,
 D_ETA1_QS, D_ETA2_QS, D_ETA3_QS) = range(25)

PARAMETER_NAMES = (
    "mode_residual", "quasi_static", "passes", "method",
    "k_o", "k_V", "k_h", "k_gamma", "k_alpha", "k_q", "kappa",
    "eb_V", "eb_gamma", "eb_alpha", "eb_q", "V_bar",
    "beta_V", "beta_gamma", "beta_alpha", "beta_q",
    "sigma_V", "sigma_gamma", "sigma_alpha", "sigma_q",
    "prior_V", "prior_gamma", "prior_alpha", "prior_q",
    "hdot_sensor", "hdot_omega", "hdot_zeta",
    "gamma_omega", "gamma_zeta", "alpha_omega", "alpha_zeta", "q_omega", "q_zeta",
    "phi_min", "phi_max", "de_min", "de_max", "premise_extension",
)
(P_MODE_RESIDUAL, P_QUASI_STATIC, P_PASSES, P_METHOD,
 P_K_O, P_K_V, P_K_H, P_K_GAMMA, P_K_ALPHA, P_K_Q, P_KAPPA,
 P_EB_V, P_EB_GAMMA, P_EB_ALPHA, P_EB_Q, P_V_BAR,
 P_BETA_V, P_BETA_GAMMA, P_BETA_ALPHA, P_BETA_Q,
 P_SIGMA_V, P_SIGMA_GAMMA, P_SIGMA_ALPHA, P_SIGMA_Q,
 P_PRIOR_V, P_PRIOR_GAMMA, P_PRIOR_ALPHA, P_PRIOR_Q,
 P_HDOT_SENSOR, P_HDOT_OMEGA, P_HDOT_ZETA,
 P_GAMMA_OMEGA, P_GAMMA_ZETA, P_ALPHA_OMEGA, P_ALPHA_ZETA, P_Q_OMEGA, P_Q_ZETA,
 P_PHI_MIN, P_PHI_MAX, P_DE_MIN, P_DE_MAX, P_PREMISE_EXTENSION) = range(42)
N_PARAMETERS = 42


@njit(cache=True, inline="always")
def _fuzzy_outputs(V, alpha_hat, gamma_hat, xc, pc, data, work):
    """The four IT2 approximators (18) at x_V = x_gamma = x_alpha = [V, alpha_hat] and
    x_q = [V, alpha_hat, gamma_hat]; regressors phi_k left in ``work[5:]``.

    The V, gamma and alpha systems share their premises: one firing, three type reductions
    (:func:`fahv.fuzzy.shared.it2_output_shared3`, bit-identical to three separate evaluations);
    the q system's firing extends theirs by gamma_hat (:func:`fahv.fuzzy.kernels.it2_fire_extended`,
    bit-identical too) when its V and alpha sets are theirs, as the settings build them.
    """
    _, kinds2, mf2, rules2, kinds3, mf3, rules3 = data
    M2 = rules2.shape[0]
    M3 = rules3.shape[0]
    method = int(pc[P_METHOD])
    x2 = work[0:2]
    x3 = work[2:5]
    x2[0] = V
    x2[1] = alpha_hat
    x3[0] = V
    x3[1] = alpha_hat
    x3[2] = gamma_hat
    o = C_THETA
    w = 5 + 3 * M2 + M3
    # the scratch as 2-D rows once for both calls (the wider system's), not reshaped per call
    if it2_work_size(kinds2, rules2) > it2_work_size(kinds3, rules3):
        scratch = it2_work_rows(kinds2, rules2, work[w:])
    else:
        scratch = it2_work_rows(kinds3, rules3, work[w:])
    y_V, y_gamma, y_alpha = it2_output_shared3(
        x2, kinds2, mf2, rules2, xc[o:o + M2], xc[o + M2:o + 2 * M2], xc[o + 2 * M2:o + 3 * M2],
        method, work[5:5 + M2], work[5 + M2:5 + 2 * M2], work[5 + 2 * M2:5 + 3 * M2], scratch)
    theta_q = xc[o + 3 * M2:o + 3 * M2 + M3]
    if pc[P_PREMISE_EXTENSION] > 0.5:
        # the firing of [V, alpha_hat] is still in the scratch: extend it by gamma_hat
        it2_fire_extended(gamma_hat, kinds3, mf3, rules3, scratch)
        y_q = it2_reduce_fired(kinds3, rules3, theta_q, method, work[5 + 3 * M2:w], scratch)[0]
    else:
        y_q = it2_output(x3, kinds3, mf3, rules3, theta_q, method, work[5 + 3 * M2:w], scratch)
    return y_V, y_gamma, y_alpha, y_q


@njit(cache=True, inline="always")
def _control_laws(qS, V, h, q, hdot, xc, r, pc, p_nom, y_V, y_gamma, y_alpha, y_q, g_V, g_gamma,
                  g_q):
    """Joint solution of (35), (36), (38), (40) and (42) by fixed-point passes.

    f_V needs delta_e (drag) and f_q needs phi (thrust moment), so (40) and (42) are solved together;
    in residual mode F_hat_k = f_k + theta_k^T phi_k with f_alpha = -f_gamma.
    """
    residual = pc[P_MODE_RESIDUAL] > 0.5
    qsb = pc[P_QUASI_STATIC] > 0.5
    gamma_hat = xc[C_GAMMA_HAT]
    alpha_hat = xc[C_ALPHA_HAT]
    e_V = V - r[R_VD]
    e_h = h - r[R_HD]
    e_gamma = gamma_hat - xc[C_GAMMA_C]
    e_alpha = alpha_hat - xc[C_ALPHA_C]
    e_q = q - xc[C_Q_C]
    gamma_d = gamma_virtual(V, e_h, r[R_HDOT_D], pc[P_K_H])                                # (35)
    phi_min = pc[P_PHI_MIN]
    phi_max = pc[P_PHI_MAX]
    delta_e_sat = 0.0
    phi_sat = clip(0.2, phi_min, phi_max)
    phi_cmd = phi_sat
    delta_e_cmd = 0.0
    F_hat_V = y_V
    F_hat_gamma = y_gamma
    F_hat_alpha = y_alpha
    F_hat_q = y_q
    alpha_d = 0.0
    q_d = 0.0
    n_pass = int(pc[P_PASSES]) if residual else 1
    # coefficient sums at the current delta_e: a pass changes delta_e once and phi once, and
    # f_gamma, f_V and eta_qs do not depend on phi, so each delta_e is evaluated once
    terms = (model_coefficients(qS, alpha_hat, delta_e_sat, qsb, p_nom) if residual
             else (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    for _ in range(n_pass):
        if residual:
            f_V, f_gamma, f_q = model_from_coefficients(qS, V, gamma_hat, phi_sat, terms, p_nom)
            F_hat_gamma = f_gamma + y_gamma
            F_hat_alpha = -f_gamma + y_alpha
            F_hat_q = f_q + y_q
        alpha_d = alpha_virtual(e_gamma, e_h, V, hdot, gamma_hat, xc[C_GAMMADOT_C], F_hat_gamma,
                                g_gamma, pc[P_K_GAMMA], pc[P_K_O], pc[P_EB_GAMMA], pc[P_KAPPA],
                                pc[P_V_BAR])                                                # (36)
        q_d = q_virtual(e_alpha, e_gamma, alpha_hat, xc[C_ALPHADOT_C], F_hat_alpha, g_gamma,
                        pc[P_K_ALPHA], pc[P_EB_ALPHA], pc[P_KAPPA])                         # (38)
        delta_e_cmd = elevator_law(e_q, e_alpha, xc[C_QDOT_C], F_hat_q, g_q, pc[P_K_Q],
                                   pc[P_EB_Q], pc[P_KAPPA])                                 # (40)
        delta_e_sat = clip(delta_e_cmd, pc[P_DE_MIN], pc[P_DE_MAX])
        if residual:
            terms = model_coefficients(qS, alpha_hat, delta_e_sat, qsb, p_nom)
            f_V, f_gamma, f_q = model_from_coefficients(qS, V, gamma_hat, phi_sat, terms, p_nom)
            F_hat_V = f_V + y_V
        phi_cmd = velocity_law(e_V, r[R_VDOT_D], F_hat_V, g_V, pc[P_K_V], pc[P_EB_V],
                               pc[P_KAPPA])                                                 # (42)
        phi_sat = clip(phi_cmd, phi_min, phi_max)
    e0, e1, e2 = terms[5], terms[6], terms[7]
    return (gamma_d, alpha_d, q_d, phi_cmd, delta_e_cmd, F_hat_V, F_hat_gamma, F_hat_alpha,
            F_hat_q, e0, e1, e2)


@njit(cache=True, inline="always")
def _adaptation(xc, work, e_V, e_gamma, e_alpha, e_q, pc, M2, M3, dxc):
    """Adaptive laws (43), (37), (39), (41) into ``dxc``."""
    o = C_THETA
    w = 5
    adaptive_law(xc[o:o + M2], work[w:w + M2], e_V, pc[P_BETA_V], pc[P_SIGMA_V], pc[P_PRIOR_V],
                 dxc[o:o + M2])
    o += M2
    w += M2
    adaptive_law(xc[o:o + M2], work[w:w + M2], e_gamma, pc[P_BETA_GAMMA], pc[P_SIGMA_GAMMA],
                 pc[P_PRIOR_GAMMA], dxc[o:o + M2])
    o += M2
    w += M2
    adaptive_law(xc[o:o + M2], work[w:w + M2], e_alpha, pc[P_BETA_ALPHA], pc[P_SIGMA_ALPHA],
                 pc[P_PRIOR_ALPHA], dxc[o:o + M2])
    o += M2
    w += M2
    adaptive_law(xc[o:o + M3], work[w:w + M3], e_q, pc[P_BETA_Q], pc[P_SIGMA_Q], pc[P_PRIOR_Q],
                 dxc[o:o + M3])


@njit(cache=True)
def fuzzy_backstepping_step(t, xc, y, r, pc, data, work, u, dxc, diag):
    """The controller kernel (contract of :mod:`fahv.control.base`): commands and ``xc'``.

    Observer (27)-(28), virtual controls (35), (36), (38), elevator (40), velocity law (42),
    adaptive laws (37), (39), (41), (43), command filters and the hdot differentiator.
    """
    p_nom = data[0]
    M2 = data[3].shape[0]
    M3 = data[6].shape[0]
    V = y[S_V]
    h = y[S_H]
    q = y[S_Q]
    gamma_hat = xc[C_GAMMA_HAT]
    alpha_hat = xc[C_ALPHA_HAT]
    # hdot from the second-order differentiator on h, or from an inertial vertical-velocity sensor
    hdot = y[S_HDOT] if pc[P_HDOT_SENSOR] > 0.5 else xc[C_HDOT_F]
    y_V, y_gamma, y_alpha, y_q = _fuzzy_outputs(V, alpha_hat, gamma_hat, xc, pc, data, work)
    qS = dynamic_pressure_area(V, h, p_nom)
    g_V, g_gamma, g_q = control_gains_at(qS, V, alpha_hat, p_nom)
    (gamma_d, alpha_d, q_d, phi_cmd, delta_e_cmd, F_hat_V, F_hat_gamma, F_hat_alpha, F_hat_q,
     e0, e1, e2) = _control_laws(qS, V, h, q, hdot, xc, r, pc, p_nom, y_V, y_gamma, y_alpha, y_q,
                                 g_V, g_gamma, g_q)
    u[0] = phi_cmd
    u[1] = delta_e_cmd
    e_V = V - r[R_VD]
    e_gamma = gamma_hat - xc[C_GAMMA_C]
    e_alpha = alpha_hat - xc[C_ALPHA_C]
    e_q = q - xc[C_Q_C]
    dxc[C_HF], dxc[C_HDOT_F] = second_order_filter(xc[C_HF], xc[C_HDOT_F], h, pc[P_HDOT_OMEGA],
                                                   pc[P_HDOT_ZETA])
    dxc[C_GAMMA_HAT], dxc[C_ALPHA_HAT] = observer_derivatives(
        gamma_hat, alpha_hat, V, hdot, q, F_hat_gamma, F_hat_alpha, g_gamma, pc[P_K_O])
    dxc[C_GAMMA_C], dxc[C_GAMMADOT_C] = second_order_filter(
        xc[C_GAMMA_C], xc[C_GAMMADOT_C], gamma_d, pc[P_GAMMA_OMEGA], pc[P_GAMMA_ZETA])
    dxc[C_ALPHA_C], dxc[C_ALPHADOT_C] = second_order_filter(
        xc[C_ALPHA_C], xc[C_ALPHADOT_C], alpha_d, pc[P_ALPHA_OMEGA], pc[P_ALPHA_ZETA])
    dxc[C_Q_C], dxc[C_QDOT_C] = second_order_filter(xc[C_Q_C], xc[C_QDOT_C], q_d, pc[P_Q_OMEGA],
                                                    pc[P_Q_ZETA])
    _adaptation(xc, work, e_V, e_gamma, e_alpha, e_q, pc, M2, M3, dxc)
    if diag.shape[0] > 0:
        o = C_THETA
        diag[D_HDOT_EST] = hdot
        diag[D_GAMMA_D] = gamma_d
        diag[D_ALPHA_D] = alpha_d
        diag[D_Q_D] = q_d
        diag[D_E_GAMMA] = e_gamma
        diag[D_E_ALPHA] = e_alpha
        diag[D_E_Q] = e_q
        diag[D_F_HAT_V] = F_hat_V
        diag[D_F_HAT_GAMMA] = F_hat_gamma
        diag[D_F_HAT_ALPHA] = F_hat_alpha
        diag[D_F_HAT_Q] = F_hat_q
        diag[D_FUZZY_V] = y_V
        diag[D_FUZZY_GAMMA] = y_gamma
        diag[D_FUZZY_ALPHA] = y_alpha
        diag[D_FUZZY_Q] = y_q
        diag[D_G_V] = g_V
        diag[D_G_GAMMA] = g_gamma
        diag[D_G_Q] = g_q
        diag[D_THETA_NORM_V] = weight_norm(xc[o:o + M2])
        diag[D_THETA_NORM_GAMMA] = weight_norm(xc[o + M2:o + 2 * M2])
        diag[D_THETA_NORM_ALPHA] = weight_norm(xc[o + 2 * M2:o + 3 * M2])
        diag[D_THETA_NORM_Q] = weight_norm(xc[o + 3 * M2:o + 3 * M2 + M3])
        diag[D_ETA1_QS] = e0
        diag[D_ETA2_QS] = e1
        diag[D_ETA3_QS] = e2


@njit(cache=True)
def init_command_filters(xc, y, r, pc, data, work):
    """Start each command filter at its own input at t = 0 with zero derivative.

    gamma_d is evaluated first, then alpha_d with gamma_c = gamma_d, then q_d with alpha_c = alpha_d.
    """
    n = xc.shape[0]
    dxc = np.zeros(n)
    u = np.zeros(2)
    diag = np.zeros(len(DIAG_NAMES))
    xc[C_GAMMADOT_C] = 0.0
    xc[C_ALPHADOT_C] = 0.0
    xc[C_QDOT_C] = 0.0
    fuzzy_backstepping_step(0.0, xc, y, r, pc, data, work, u, dxc, diag)
    xc[C_GAMMA_C] = diag[D_GAMMA_D]
    fuzzy_backstepping_step(0.0, xc, y, r, pc, data, work, u, dxc, diag)
    xc[C_ALPHA_C] = diag[D_ALPHA_D]
    fuzzy_backstepping_step(0.0, xc, y, r, pc, data, work, u, dxc, diag)
    xc[C_Q_C] = diag[D_Q_D]


def premise_grids(fz) -> tuple:
    """Packed premises ``(kinds2, mf2, rules2, kinds3, mf3, rules3)`` of the two grids of a
    controller's ``[fuzzy]`` settings ``fz`` (``V_range``, ``alpha_range``, ``gamma_range``,
    ``n_sets``, ``width``, ``sigma_ratio``): [V, alpha_hat] and [V, alpha_hat, gamma_hat]."""
    from fahv.fuzzy.system import grid_system

    two = grid_system([fz.V_range, fz.alpha_range], n_sets=fz.n_sets, width=fz.width,
                      sigma_ratio=fz.sigma_ratio)
    three = grid_system([fz.V_range, fz.alpha_range, fz.gamma_range], n_sets=fz.n_sets,
                        width=fz.width, sigma_ratio=fz.sigma_ratio)
    return (*two.packed(), *three.packed())


def controller_limits(envelope, k_ec: float) -> tuple[float, float]:
    """Elevator limits intersected with the canard's through delta_c = k_ec delta_e."""
    de_lo, de_hi = envelope.delta_e_min, envelope.delta_e_max
    if k_ec != 0.0:
        dc_lo, dc_hi = sorted((envelope.delta_c_min / k_ec, envelope.delta_c_max / k_ec))
        de_lo, de_hi = max(de_lo, dc_lo), min(de_hi, dc_hi)
    return de_lo, de_hi


class FuzzyBacksteppingController(ControllerBlock):
    """The adaptive IT2 fuzzy output-feedback controller of the paper, from its settings.

    Parameters
    ----------
    settings : ControllerSettings
        Gains, robust terms, adaptation, fuzzy premises and filters (a preset or a TOML file).
    theta0 : tuple of 4 arrays, optional
        Initial adaptive weights (V, gamma, alpha, q); default drawn from the scenario's seed.
    """

    kernel = fuzzy_backstepping_step
    state_names = STATE_NAMES
    diag_names = DIAG_NAMES
    estimates = {"alpha_hat": C_ALPHA_HAT, "gamma_hat": C_GAMMA_HAT}
    stored_states = C_THETA

    def __init__(self, settings, theta0: tuple | None = None) -> None:
        self.settings = settings
        self.name = settings.name
        self.theta0 = theta0

    def premise_arrays(self) -> tuple:
        """Packed fuzzy premises ``(kinds2, mf2, rules2, kinds3, mf3, rules3)``.

        The [V, alpha_hat] grid serves the V, gamma and alpha channels, the
        [V, alpha_hat, gamma_hat] grid the q channel.
        """
        return premise_grids(self.settings.fuzzy)

    def parameter_array(self, envelope, k_ec: float) -> np.ndarray:
        """The kernel's parameters (:data:`PARAMETER_NAMES`)."""
        s = self.settings
        g, rb, a, f = s.gains, s.robust, s.adaptation, s.filters
        de_lo, de_hi = controller_limits(envelope, k_ec)
        values = {
            "mode_residual": 1.0 if s.mode == "residual" else 0.0,
            "quasi_static": 1.0 if s.quasi_static_bending else 0.0,
            "passes": float(s.fixed_point_passes),
            "method": float(method_code(s.fuzzy.type_reduction)),
            "k_o": g.k_o, "k_V": g.k_V, "k_h": g.k_h, "k_gamma": g.k_gamma, "k_alpha": g.k_alpha,
            "k_q": g.k_q, "kappa": g.kappa,
            "eb_V": rb.eb_V, "eb_gamma": rb.eb_gamma, "eb_alpha": rb.eb_alpha, "eb_q": rb.eb_q,
            "V_bar": rb.V_bar,
            "beta_V": a.beta_V, "beta_gamma": a.beta_gamma, "beta_alpha": a.beta_alpha,
            "beta_q": a.beta_q,
            "sigma_V": a.sigma_V, "sigma_gamma": a.sigma_gamma, "sigma_alpha": a.sigma_alpha,
            "sigma_q": a.sigma_q,
            "prior_V": a.theta_prior_V, "prior_gamma": a.theta_prior_gamma,
            "prior_alpha": a.theta_prior_alpha, "prior_q": a.theta_prior_q,
            "hdot_sensor": 1.0 if f.hdot_source == "true" else 0.0,
            "hdot_omega": f.hdot_omega, "hdot_zeta": f.hdot_zeta,
            "gamma_omega": f.gamma_omega, "gamma_zeta": f.gamma_zeta,
            "alpha_omega": f.alpha_omega, "alpha_zeta": f.alpha_zeta,
            "q_omega": f.q_omega, "q_zeta": f.q_zeta,
            "phi_min": envelope.phi_act_min, "phi_max": envelope.phi_act_max,
            "de_min": de_lo, "de_max": de_hi,
            # x_q extends x_V by gamma_hat on the same sets: the q system's firing reuses theirs
            "premise_extension": 1.0 if is_grid_extension(*self.premise_arrays()) else 0.0,
        }
        assert set(values) == set(PARAMETER_NAMES)
        return np.array([values[n] for n in PARAMETER_NAMES], dtype=float)

    def build(self, vehicle, scenario, envelope, y0, r0, u0) -> ControllerArrays:
        """Parameters, premises and the initial state (module docstring of :mod:`base`).

        alpha_hat(0) is the nominal model's level trim at the initial V and h, gamma_hat(0) = 0,
        the differentiator starts at (h0, 0) and the command filters at their inputs.
        """
        from fahv.config import ConfigError
        from fahv.vehicle.trim import trim_level

        fz = self.premise_arrays()
        sizes = (fz[2].shape[0],) * 3 + (fz[5].shape[0],)
        th = self.theta0 if self.theta0 is not None else self.settings.theta0(scenario.seed, sizes)
        for k, (arr, n) in enumerate(zip(th, sizes)):
            if np.shape(arr) != (n,):
                raise ConfigError(f"theta0[{k}] must have shape ({n},), got {np.shape(arr)}")
        pc = self.parameter_array(envelope, vehicle.k_ec)
        p_nom = vehicle.to_array()
        p_nom.setflags(write=False)   # like the premises: numba's parallel loops want one kind
        data = (p_nom, *fz)
        xc = np.zeros(C_THETA + sum(sizes))
        xc[C_HF] = y0[S_H]
        trim = trim_level(y0[S_V], y0[S_H], vehicle)
        xc[C_ALPHA_HAT] = trim.alpha
        xc[C_THETA:] = np.concatenate([np.asarray(a, dtype=float) for a in th])
        kinds2, _, rules2, kinds3, _, rules3 = fz
        fuzzy_scratch = max(it2_work_size(kinds2, rules2), it2_work_size(kinds3, rules3))
        n_work = 5 + 3 * sizes[0] + sizes[3] + fuzzy_scratch
        work = np.zeros(n_work)
        init_command_filters(xc, np.asarray(y0, float), np.asarray(r0, float), pc, data, work)
        self.theta_sizes = sizes
        return ControllerArrays(params=pc, data=data, x0=xc, n_work=n_work)

    def eigenvalues(self) -> list[complex]:
        """Poles of the differentiator and the three command filters (second order each)."""
        f = self.settings.filters
        out = []
        for w, z in ((f.hdot_omega, f.hdot_zeta), (f.gamma_omega, f.gamma_zeta),
                     (f.alpha_omega, f.alpha_zeta), (f.q_omega, f.q_zeta)):
            out.extend(np.roots([1.0, 2.0 * z * w, w * w]).tolist())
        out.append(-self.settings.gains.k_o)
        return out

    def describe(self) -> dict:
        """The settings as plain data."""
        return to_mapping(self.settings)
