"""The compiled closed loop: plant, observer, fuzzy systems, controller, filters and RK4 integrator.

The closed loop is one autonomous ODE (plus the step commands) in the state ``z``:

====================  =======================================================================
``z[0:11]``           plant state (:data:`fahv.vehicle.eom.STATE_NAMES`)
``z[11:13]``          velocity prefilter: V_d, Vdot_d
``z[13:15]``          altitude prefilter: h_d, hdot_d
``z[15:17]``          hdot differentiator: h_f, hdot_f
``z[17:19]``          observer: gamma_hat, alpha_hat
``z[19:25]``          command filters: gamma_c, gammadot_c, alpha_c, alphadot_c, q_c, qdot_c
``z[25:]``            adaptive weights theta_V, theta_gamma, theta_alpha, theta_q
====================  =======================================================================

so a run is a pure function of its initial state (which holds theta(0) drawn from the seed) and its
configuration. The same kernels serve one run (:func:`integrate`) and a batch (:func:`integrate_batch`,
``numba.prange`` over runs). Only V, h and q of the plant state are read by the controller; the
truth alpha and gamma are read only for the diagnostics (observer errors).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fahv.control.adaptive import adaptive_law
from fahv.control.backstepping import (alpha_virtual, elevator_law, gamma_virtual, q_virtual,
                                       velocity_law)
from fahv.control.filters import second_order_filter
from fahv.control.model import control_gains, control_oriented_model
from fahv.control.observer import observer_derivatives
from fahv.fuzzy.kernels import it2_output
from fahv.vehicle.envelope import envelope_check
from fahv.vehicle.eom import plant_rhs
from fahv.vehicle.parameters import I_K_EC

N_PLANT = 11
Z_VD, Z_VDOT_D, Z_HD, Z_HDOT_D, Z_HF, Z_HDOT_F = 11, 12, 13, 14, 15, 16
Z_GAMMA_HAT, Z_ALPHA_HAT = 17, 18
Z_GAMMA_C, Z_GAMMADOT_C, Z_ALPHA_C, Z_ALPHADOT_C, Z_Q_C, Z_QDOT_C = 19, 20, 21, 22, 23, 24
Z_THETA = 25

CONTROLLER_STATE_NAMES = ("V_d", "Vdot_d", "h_d", "hdot_d", "h_f", "hdot_f", "gamma_hat",
                          "alpha_hat", "gamma_c", "gammadot_c", "alpha_c", "alphadot_c", "q_c",
                          "qdot_c")

# Closed-loop configuration array c: controller settings, limits and scenario commands.
CONFIG_NAMES = (
    "mode_residual", "quasi_static", "passes", "method",
    "k_o", "k_V", "k_h", "k_gamma", "k_alpha", "k_q", "kappa",
    "eb_V", "eb_gamma", "eb_alpha", "eb_q", "V_bar",
    "beta_V", "beta_gamma", "beta_alpha", "beta_q",
    "sigma_V", "sigma_gamma", "sigma_alpha", "sigma_q",
    "prior_V", "prior_gamma", "prior_alpha", "prior_q",
    "hdot_true", "hdot_omega", "hdot_zeta",
    "gamma_omega", "gamma_zeta", "alpha_omega", "alpha_zeta", "q_omega", "q_zeta",
    "phi_min", "phi_max", "de_min", "de_max",
    "V_cmd0", "V_step", "h_cmd0", "h_step", "t_step",
    "pre_V_omega", "pre_V_zeta", "pre_h_omega", "pre_h_zeta",
    "t_settle",
)
for _i, _n in enumerate(CONFIG_NAMES):
    globals()["C_" + _n.upper()] = _i
N_CONFIG = len(CONFIG_NAMES)

# Diagnostic channels written by the right-hand side (one row per output sample).
DIAG_NAMES = (
    "e_V", "e_h", "hdot_est",
    "gamma_d", "alpha_d", "q_d", "e_gamma", "e_alpha", "e_q",
    "phi_cmd", "delta_e_cmd", "phi", "delta_e", "delta_c",
    "F_hat_V", "F_hat_gamma", "F_hat_alpha", "F_hat_q",
    "fuzzy_V", "fuzzy_gamma", "fuzzy_alpha", "fuzzy_q",
    "g_V", "g_gamma", "g_q",
    "theta_norm_V", "theta_norm_gamma", "theta_norm_alpha", "theta_norm_q",
    "alpha_error", "gamma_error", "eta1_qs", "eta2_qs", "eta3_qs",
    "sat_phi", "sat_delta_e",
)
for _i, _n in enumerate(DIAG_NAMES):
    globals()["D_" + _n.upper()] = _i
N_DIAG = len(DIAG_NAMES)

# Run measures accumulated in the compiled loop (SPEC section 5).
METRIC_NAMES = (
    "max_abs_e_V", "max_abs_e_V_settled", "sum_sq_e_V", "sum_sq_e_V_settled",
    "max_abs_e_h", "max_abs_e_h_settled", "sum_sq_e_h", "sum_sq_e_h_settled",
    "max_abs_alpha_error", "max_abs_alpha_error_settled",
    "max_abs_gamma_error", "max_abs_gamma_error_settled",
    "phi_min", "phi_max", "delta_e_min", "delta_e_max", "alpha_min", "alpha_max", "q_min", "q_max",
    "eta1_min", "eta1_max", "eta2_min", "eta2_max", "eta3_min", "eta3_max",
    "time_sat_phi", "time_sat_delta_e", "time_sat_phi_settled", "time_sat_delta_e_settled",
    "n_steps", "n_steps_settled",
)
for _i, _n in enumerate(METRIC_NAMES):
    globals()["M_" + _n.upper()] = _i
N_METRICS = len(METRIC_NAMES)
del _i, _n

STATUS_OK, STATUS_NONFINITE, STATUS_ENVELOPE = 0, 1, 2


@njit(cache=True, inline="always")
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True, inline="always")
def _norm(v):
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i] * v[i]
    return math.sqrt(s)


@njit(cache=True)
def closed_loop_rhs(t, z, p_truth, p_nom, c, fz, work, dz, diag):
    """Closed-loop derivative dz = F(t, z); writes the diagnostics into ``diag`` when it has room.

    Parameters
    ----------
    t : float
        Time, s (only the step commands depend on it).
    z : ndarray
        Closed-loop state (module docstring).
    p_truth, p_nom : ndarray
        Truth-model and nominal parameter arrays (the controller uses only ``p_nom``).
    c : ndarray
        Configuration array (:data:`CONFIG_NAMES`).
    fz : tuple
        Packed fuzzy premises ``(kinds2, mf2, rules2, kinds3, mf3, rules3)``: the [V, alpha_hat]
        system used by the V, gamma and alpha channels and the [V, alpha_hat, gamma_hat] system of q.
    work : ndarray
        Scratch of length >= 5 + 3 * M2 + M3.
    dz, diag : ndarray
        Outputs (``diag`` may be empty).
    """
    kinds2, mf2, rules2, kinds3, mf3, rules3 = fz
    M2 = rules2.shape[0]
    M3 = rules3.shape[0]
    V = z[0]
    h = z[1]
    q = z[4]
    V_d = z[Z_VD]
    Vdot_d = z[Z_VDOT_D]
    h_d = z[Z_HD]
    hdot_d = z[Z_HDOT_D]
    gamma_hat = z[Z_GAMMA_HAT]
    alpha_hat = z[Z_ALPHA_HAT]
    gamma_c = z[Z_GAMMA_C]
    gammadot_c = z[Z_GAMMADOT_C]
    alpha_c = z[Z_ALPHA_C]
    alphadot_c = z[Z_ALPHADOT_C]
    q_c = z[Z_Q_C]
    qdot_c = z[Z_QDOT_C]
    o_V = Z_THETA
    o_g = o_V + M2
    o_a = o_g + M2
    o_q = o_a + M2
    theta_V = z[o_V:o_g]
    theta_gamma = z[o_g:o_a]
    theta_alpha = z[o_a:o_q]
    theta_q = z[o_q:o_q + M3]

    # hdot: second-order differentiator on the measured h, or the true rate (inertial unit)
    hdot = V * math.sin(z[2]) if c[C_HDOT_TRUE] > 0.5 else z[Z_HDOT_F]

    # IT2 fuzzy approximators (18): x_V = x_gamma = x_alpha = [V, alpha_hat], x_q adds gamma_hat
    method = int(c[C_METHOD])
    x2 = work[0:2]
    x3 = work[2:5]
    x2[0] = V
    x2[1] = alpha_hat
    x3[0] = V
    x3[1] = alpha_hat
    x3[2] = gamma_hat
    phi_V = work[5:5 + M2]
    phi_gamma = work[5 + M2:5 + 2 * M2]
    phi_alpha = work[5 + 2 * M2:5 + 3 * M2]
    phi_q = work[5 + 3 * M2:5 + 3 * M2 + M3]
    y_V = it2_output(x2, kinds2, mf2, rules2, theta_V, method, phi_V)
    y_gamma = it2_output(x2, kinds2, mf2, rules2, theta_gamma, method, phi_gamma)
    y_alpha = it2_output(x2, kinds2, mf2, rules2, theta_alpha, method, phi_alpha)
    y_q = it2_output(x3, kinds3, mf3, rules3, theta_q, method, phi_q)

    g_V, g_gamma, g_q = control_gains(V, h, alpha_hat, p_nom)
    residual = c[C_MODE_RESIDUAL] > 0.5
    qsb = c[C_QUASI_STATIC] > 0.5

    e_V = V - V_d
    e_h = h - h_d
    e_gamma = gamma_hat - gamma_c
    e_alpha = alpha_hat - alpha_c
    e_q = q - q_c
    gamma_d = gamma_virtual(V, e_h, hdot_d, c[C_K_H])                                   # (35)

    # Joint solution of (40) and (42): f_V needs delta_e (drag), f_q needs phi (thrust moment).
    phi_min = c[C_PHI_MIN]
    phi_max = c[C_PHI_MAX]
    de_min = c[C_DE_MIN]
    de_max = c[C_DE_MAX]
    delta_e_sat = 0.0
    phi_sat = _clip(0.2, phi_min, phi_max)
    phi_cmd = phi_sat
    delta_e_cmd = 0.0
    F_hat_V = y_V
    F_hat_gamma = y_gamma
    F_hat_alpha = y_alpha
    F_hat_q = y_q
    alpha_d = 0.0
    q_d = 0.0
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    n_pass = int(c[C_PASSES]) if residual else 1
    for _ in range(n_pass):
        if residual:
            f_V, f_gamma, f_q, e0, e1, e2 = control_oriented_model(
                V, h, alpha_hat, gamma_hat, phi_sat, delta_e_sat, qsb, p_nom)
            F_hat_gamma = f_gamma + y_gamma
            F_hat_alpha = -f_gamma + y_alpha                       # f_alpha = -f_gamma (SPEC 4.1)
            F_hat_q = f_q + y_q
        alpha_d = alpha_virtual(e_gamma, e_h, V, hdot, gamma_hat, gammadot_c, F_hat_gamma,
                                g_gamma, c[C_K_GAMMA], c[C_K_O], c[C_EB_GAMMA], c[C_KAPPA],
                                c[C_V_BAR])                                              # (36)
        q_d = q_virtual(e_alpha, e_gamma, alpha_hat, alphadot_c, F_hat_alpha, g_gamma,
                        c[C_K_ALPHA], c[C_EB_ALPHA], c[C_KAPPA])                         # (38)
        delta_e_cmd = elevator_law(e_q, e_alpha, qdot_c, F_hat_q, g_q, c[C_K_Q], c[C_EB_Q],
                                   c[C_KAPPA])                                           # (40)
        delta_e_sat = _clip(delta_e_cmd, de_min, de_max)
        if residual:
            f_V, f_gamma, f_q, e0, e1, e2 = control_oriented_model(
                V, h, alpha_hat, gamma_hat, phi_sat, delta_e_sat, qsb, p_nom)
            F_hat_V = f_V + y_V
        phi_cmd = velocity_law(e_V, Vdot_d, F_hat_V, g_V, c[C_K_V], c[C_EB_V], c[C_KAPPA])  # (42)
        phi_sat = _clip(phi_cmd, phi_min, phi_max)

    # plant
    plant_rhs(z[0:N_PLANT], phi_sat, delta_e_sat, p_truth, dz[0:N_PLANT])
    # reference prefilters
    V_cmd = c[C_V_CMD0] + (c[C_V_STEP] if t >= c[C_T_STEP] else 0.0)
    h_cmd = c[C_H_CMD0] + (c[C_H_STEP] if t >= c[C_T_STEP] else 0.0)
    dz[Z_VD], dz[Z_VDOT_D] = second_order_filter(V_d, Vdot_d, V_cmd, c[C_PRE_V_OMEGA],
                                                 c[C_PRE_V_ZETA])
    dz[Z_HD], dz[Z_HDOT_D] = second_order_filter(h_d, hdot_d, h_cmd, c[C_PRE_H_OMEGA],
                                                 c[C_PRE_H_ZETA])
    dz[Z_HF], dz[Z_HDOT_F] = second_order_filter(z[Z_HF], z[Z_HDOT_F], h, c[C_HDOT_OMEGA],
                                                 c[C_HDOT_ZETA])
    # observer (27)-(28)
    dz[Z_GAMMA_HAT], dz[Z_ALPHA_HAT] = observer_derivatives(
        gamma_hat, alpha_hat, V, hdot, q, F_hat_gamma, F_hat_alpha, g_gamma, c[C_K_O])
    # command filters
    dz[Z_GAMMA_C], dz[Z_GAMMADOT_C] = second_order_filter(gamma_c, gammadot_c, gamma_d,
                                                          c[C_GAMMA_OMEGA], c[C_GAMMA_ZETA])
    dz[Z_ALPHA_C], dz[Z_ALPHADOT_C] = second_order_filter(alpha_c, alphadot_c, alpha_d,
                                                          c[C_ALPHA_OMEGA], c[C_ALPHA_ZETA])
    dz[Z_Q_C], dz[Z_QDOT_C] = second_order_filter(q_c, qdot_c, q_d, c[C_Q_OMEGA], c[C_Q_ZETA])
    # adaptive laws (43), (37), (39), (41)
    adaptive_law(theta_V, phi_V, e_V, c[C_BETA_V], c[C_SIGMA_V], c[C_PRIOR_V], dz[o_V:o_g])
    adaptive_law(theta_gamma, phi_gamma, e_gamma, c[C_BETA_GAMMA], c[C_SIGMA_GAMMA],
                 c[C_PRIOR_GAMMA], dz[o_g:o_a])
    adaptive_law(theta_alpha, phi_alpha, e_alpha, c[C_BETA_ALPHA], c[C_SIGMA_ALPHA],
                 c[C_PRIOR_ALPHA], dz[o_a:o_q])
    adaptive_law(theta_q, phi_q, e_q, c[C_BETA_Q], c[C_SIGMA_Q], c[C_PRIOR_Q], dz[o_q:o_q + M3])

    if diag.shape[0] >= N_DIAG:
        diag[D_E_V] = e_V
        diag[D_E_H] = e_h
        diag[D_HDOT_EST] = hdot
        diag[D_GAMMA_D] = gamma_d
        diag[D_ALPHA_D] = alpha_d
        diag[D_Q_D] = q_d
        diag[D_E_GAMMA] = e_gamma
        diag[D_E_ALPHA] = e_alpha
        diag[D_E_Q] = e_q
        diag[D_PHI_CMD] = phi_cmd
        diag[D_DELTA_E_CMD] = delta_e_cmd
        diag[D_PHI] = phi_sat
        diag[D_DELTA_E] = delta_e_sat
        diag[D_DELTA_C] = p_truth[I_K_EC] * delta_e_sat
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
        diag[D_THETA_NORM_V] = _norm(theta_V)
        diag[D_THETA_NORM_GAMMA] = _norm(theta_gamma)
        diag[D_THETA_NORM_ALPHA] = _norm(theta_alpha)
        diag[D_THETA_NORM_Q] = _norm(theta_q)
        diag[D_ALPHA_ERROR] = z[3] - alpha_hat
        diag[D_GAMMA_ERROR] = z[2] - gamma_hat
        diag[D_ETA1_QS] = e0
        diag[D_ETA2_QS] = e1
        diag[D_ETA3_QS] = e2
        diag[D_SAT_PHI] = 1.0 if (phi_cmd < phi_min or phi_cmd > phi_max) else 0.0
        diag[D_SAT_DELTA_E] = 1.0 if (delta_e_cmd < de_min or delta_e_cmd > de_max) else 0.0


@njit(cache=True)
def init_command_filters(z, p_truth, p_nom, c, fz):
    """Start each command filter at its own input at t = 0 with zero derivative (SPEC 4.6).

    gamma_d is evaluated first, then alpha_d with gamma_c = gamma_d, then q_d with alpha_c = alpha_d.
    """
    n = z.shape[0]
    work = np.zeros(n)
    dz = np.zeros(n)
    diag = np.zeros(N_DIAG)
    z[Z_GAMMADOT_C] = 0.0
    z[Z_ALPHADOT_C] = 0.0
    z[Z_QDOT_C] = 0.0
    closed_loop_rhs(0.0, z, p_truth, p_nom, c, fz, work, dz, diag)
    z[Z_GAMMA_C] = diag[D_GAMMA_D]
    closed_loop_rhs(0.0, z, p_truth, p_nom, c, fz, work, dz, diag)
    z[Z_ALPHA_C] = diag[D_ALPHA_D]
    closed_loop_rhs(0.0, z, p_truth, p_nom, c, fz, work, dz, diag)
    z[Z_Q_C] = diag[D_Q_D]


@njit(cache=True)
def _init_metrics(m):
    for i in range(m.shape[0]):
        m[i] = 0.0
    for i in (M_PHI_MIN, M_DELTA_E_MIN, M_ALPHA_MIN, M_Q_MIN, M_ETA1_MIN, M_ETA2_MIN, M_ETA3_MIN):
        m[i] = np.inf
    for i in (M_PHI_MAX, M_DELTA_E_MAX, M_ALPHA_MAX, M_Q_MAX, M_ETA1_MAX, M_ETA2_MAX, M_ETA3_MAX):
        m[i] = -np.inf


@njit(cache=True, inline="always")
def _minmax(m, i_min, i_max, v):
    if v < m[i_min]:
        m[i_min] = v
    if v > m[i_max]:
        m[i_max] = v


@njit(cache=True)
def _accumulate(m, t, z, diag, dt, t_settle):
    """Update the run measures with the state and diagnostics at the start of a step."""
    e_V = abs(diag[D_E_V])
    e_h = abs(diag[D_E_H])
    ea = abs(diag[D_ALPHA_ERROR])
    eg = abs(diag[D_GAMMA_ERROR])
    m[M_MAX_ABS_E_V] = max(m[M_MAX_ABS_E_V], e_V)
    m[M_MAX_ABS_E_H] = max(m[M_MAX_ABS_E_H], e_h)
    m[M_SUM_SQ_E_V] += e_V * e_V
    m[M_SUM_SQ_E_H] += e_h * e_h
    m[M_MAX_ABS_ALPHA_ERROR] = max(m[M_MAX_ABS_ALPHA_ERROR], ea)
    m[M_MAX_ABS_GAMMA_ERROR] = max(m[M_MAX_ABS_GAMMA_ERROR], eg)
    _minmax(m, M_PHI_MIN, M_PHI_MAX, diag[D_PHI])
    _minmax(m, M_DELTA_E_MIN, M_DELTA_E_MAX, diag[D_DELTA_E])
    _minmax(m, M_ALPHA_MIN, M_ALPHA_MAX, z[3])
    _minmax(m, M_Q_MIN, M_Q_MAX, z[4])
    _minmax(m, M_ETA1_MIN, M_ETA1_MAX, z[5])
    _minmax(m, M_ETA2_MIN, M_ETA2_MAX, z[7])
    _minmax(m, M_ETA3_MIN, M_ETA3_MAX, z[9])
    m[M_TIME_SAT_PHI] += dt * diag[D_SAT_PHI]
    m[M_TIME_SAT_DELTA_E] += dt * diag[D_SAT_DELTA_E]
    m[M_N_STEPS] += 1.0
    if t >= t_settle:
        m[M_MAX_ABS_E_V_SETTLED] = max(m[M_MAX_ABS_E_V_SETTLED], e_V)
        m[M_MAX_ABS_E_H_SETTLED] = max(m[M_MAX_ABS_E_H_SETTLED], e_h)
        m[M_SUM_SQ_E_V_SETTLED] += e_V * e_V
        m[M_SUM_SQ_E_H_SETTLED] += e_h * e_h
        m[M_MAX_ABS_ALPHA_ERROR_SETTLED] = max(m[M_MAX_ABS_ALPHA_ERROR_SETTLED], ea)
        m[M_MAX_ABS_GAMMA_ERROR_SETTLED] = max(m[M_MAX_ABS_GAMMA_ERROR_SETTLED], eg)
        m[M_TIME_SAT_PHI_SETTLED] += dt * diag[D_SAT_PHI]
        m[M_TIME_SAT_DELTA_E_SETTLED] += dt * diag[D_SAT_DELTA_E]
        m[M_N_STEPS_SETTLED] += 1.0


@njit(cache=True)
def _all_finite(v):
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def integrate(z, dt, n_steps, decim, p_truth, p_nom, c, fz, env, out_t, out_z, out_d, sel,
              metrics):
    """Fixed-step classical RK4 of the closed loop from t = 0, in place on ``z``.

    Parameters
    ----------
    z : ndarray
        Initial closed-loop state; holds the last finite state on return.
    dt : float
        Step, s.
    n_steps : int
        Number of steps.
    decim : int
        Store one output sample every ``decim`` steps (and the first); ``out_*`` must have room
        for ``n_steps // decim + 1`` rows.
    p_truth, p_nom, c, fz
        See :func:`closed_loop_rhs`.
    env : ndarray
        Envelope array (:meth:`fahv.vehicle.envelope.Envelope.to_array`).
    out_t, out_z, out_d : ndarray
        Outputs: time, selected states (columns ``sel``) and all diagnostics. ``out_z`` may have
        zero columns.
    sel : ndarray of int
        State indices stored in ``out_z``.
    metrics : ndarray (N_METRICS,)
        Run measures, accumulated at the start of every step.

    Returns
    -------
    (status, steps_done, n_out, envelope_code)
        ``status`` is STATUS_OK, STATUS_NONFINITE or STATUS_ENVELOPE; on a stop ``z`` is the last
        finite in-envelope state, reached after ``steps_done`` steps.
    """
    n = z.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    zt = np.empty(n)
    work = np.zeros(n)
    diag = np.zeros(N_DIAG)
    nodiag = np.zeros(0)
    _init_metrics(metrics)
    t_settle = c[C_T_SETTLE]
    n_out = 0
    half = 0.5 * dt
    for step in range(n_steps + 1):
        t = step * dt
        closed_loop_rhs(t, z, p_truth, p_nom, c, fz, work, k1, diag)
        code = envelope_check(z[0:N_PLANT], env)
        finite = _all_finite(k1) and _all_finite(diag)
        if step % decim == 0 or step == n_steps or code != 0 or not finite:
            if n_out < out_t.shape[0]:
                out_t[n_out] = t
                for j in range(sel.shape[0]):
                    out_z[n_out, j] = z[sel[j]]
                for j in range(N_DIAG):
                    out_d[n_out, j] = diag[j]
                n_out += 1
        if not finite:
            return STATUS_NONFINITE, step, n_out, 0
        if code != 0:
            return (STATUS_ENVELOPE if code > 0 else STATUS_NONFINITE), step, n_out, code
        if step == n_steps:
            break
        _accumulate(metrics, t, z, diag, dt, t_settle)
        for i in range(n):
            zt[i] = z[i] + half * k1[i]
        closed_loop_rhs(t + half, zt, p_truth, p_nom, c, fz, work, k2, nodiag)
        for i in range(n):
            zt[i] = z[i] + half * k2[i]
        closed_loop_rhs(t + half, zt, p_truth, p_nom, c, fz, work, k3, nodiag)
        for i in range(n):
            zt[i] = z[i] + dt * k3[i]
        closed_loop_rhs(t + dt, zt, p_truth, p_nom, c, fz, work, k4, nodiag)
        for i in range(n):
            zt[i] = z[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if not _all_finite(zt):
            return STATUS_NONFINITE, step + 1, n_out, 0
        for i in range(n):
            z[i] = zt[i]
    return STATUS_OK, n_steps, n_out, 0


@njit(cache=True, parallel=True)
def integrate_batch(z0, dt, n_steps, decim, p_truth, p_nom, c, fz, env, out_t, out_d, diag_sel,
                    metrics, status, steps_done, env_code, z_final):
    """Integrate a batch of closed loops in parallel (``prange`` over runs); same kernels as one run.

    ``z0`` (R, n) and ``p_truth`` (R, n_params) hold one row per run; ``out_d`` (R, n_out, k) keeps
    the diagnostic channels ``diag_sel`` at the output rate (k may be 0); ``metrics`` (R, N_METRICS).
    """
    R = z0.shape[0]
    n_out_max = out_t.shape[1]
    for r in prange(R):
        z = z0[r].copy()
        ot = np.empty(n_out_max)
        oz = np.empty((n_out_max, 0))
        od = np.empty((n_out_max, N_DIAG))
        sel = np.empty(0, dtype=np.int64)
        st, nd, n_out, code = integrate(z, dt, n_steps, decim, p_truth[r], p_nom, c, fz, env,
                                        ot, oz, od, sel, metrics[r])
        status[r] = st
        steps_done[r] = nd
        env_code[r] = code
        for i in range(n_out_max):
            if i < n_out:
                out_t[r, i] = ot[i]
                for j in range(diag_sel.shape[0]):
                    out_d[r, i, j] = od[i, diag_sel[j]]
            else:
                out_t[r, i] = np.nan
                for j in range(diag_sel.shape[0]):
                    out_d[r, i, j] = np.nan
        for i in range(z.shape[0]):
            z_final[r, i] = z[i]
