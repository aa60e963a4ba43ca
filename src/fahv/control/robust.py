"""The ``robust`` controller block: ours, beyond the paper (docs/robust.md).

It keeps the paper's architecture -- an observer for gamma and alpha from the measured V, h, q;
backstepping h -> gamma -> alpha -> q -> delta_e with the laws (35), (36), (38), (40) and the
velocity law (42) (the same kernels as :mod:`fahv.control.backstepping`); IT2 fuzzy approximators
(18) with adaptive consequents -- and changes what made the paper's design fragile:

- the observer (R2)-(R3) is driven by the altitude innovation h - h_hat, with output injection
  into gamma_hat and alpha_hat and a gyro-bias estimate: h is never differentiated;
- command-filtered backstepping with magnitude- and rate-limited filters (R4) and compensated
  tracking errors (R5) (Farrell-Polycarpou), which also carry the actuator limits;
- angle-of-attack, pitch-rate and flight-path protection in the limited command filters, with
  the alpha command kept inside the range the elevator can trim (R4b) and the thrust cut while
  the elevator law asks for more than the surface has (R4c);
- a reference governor (R6) that follows the reference within what the vehicle can do, the
  altitude's acceleration within what the trimmable alpha range allows (R6a);
- an estimate of the elevator's effectiveness next to the moment residual (R12c);
- adaptive laws with normalized regressors, dead-zones and projection onto boxes (R7)-(R8);
- a notch on the measured pitch rate at the first bending mode (R1);
- optionally (the ``robust-ins`` preset) an inertial vertical velocity fused in the observer
  (R2b)-(R3b) and the pitch-rate predictor's injection cancelled by the elevator law (R12d).

Controller state ``xc``: :data:`STATE_NAMES`, then the weights theta_V, theta_gamma (the lift
residual, learned by the observer) and theta_q.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fahv.config import to_mapping
from fahv.control.adaptive import weight_norm
from fahv.control.backstepping import (alpha_virtual, elevator_law, gamma_virtual, q_virtual,
                                       velocity_law)
from fahv.control.base import ControllerArrays, ControllerBlock
from fahv.control.model import control_gains_at, control_oriented_model_at, dynamic_pressure_area
from fahv.control.presets import register_preset
from fahv.control.references import R_HD, R_HDDOT_D, R_HDOT_D, R_VD, R_VDDOT_D, R_VDOT_D
from fahv.control.robust_kernels import (
    KF_B, KF_D, KF_G, KF_GAMMA, KF_THETA, KF_Y, N_KF, N_KF_PACKED, alpha_filter_omega,
    altitude_gain_factor, altitude_observer, compensation_derivative, dead_zone, engagement_boost,
    fuel_bounds, governor_axis, innovation_consistency, lift_slope, limited_command_filter,
    notch_derivatives, notch_output, packed_index, pitch_rate_predictor, predictor_gains,
    projected_law, riccati_derivative, riccati_vertical_velocity, thrust_lift, trim_alpha_bounds,
    unpack_covariance, velocity_observer, vertical_velocity_injection)
from fahv.control.robust_settings import (VERTICAL_VELOCITY_CHECK_SPEED, RobustSettings,
                                         load_robust)
from fahv.fuzzy.kernels import it2_output, it2_work_size
from fahv.fuzzy.system import method_code
from fahv.vehicle.actuators import clip
from fahv.vehicle.parameters import I_IYY, I_M, I_ZT
from fahv.vehicle.sensors import S_H, S_HDOT, S_Q, S_V

__all__ = ["RobustController", "robust_step", "STATE_NAMES", "DIAG_NAMES", "PARAMETER_NAMES"]

KF_NAMES = ("y", "gamma", "theta", "d", "g", "b")
#: Controller states: estimates (observers R2, R12, R13; adaptive lift slope, thrust
#: effectiveness), notch, governor, command filters, compensating signals, then the covariance.
STATE_NAMES = ("h_hat", "gamma_hat", "alpha_hat", "b_hat", "g_hat", "c_hat", "q_hat", "delta_e_m",
               "V_hat", "phi_m", "notch_x", "notch_xdot", "h_g", "hdot_g", "V_g", "Vdot_g", "gamma_fb_c",
               "gammadot_fb_c", "alpha_c", "alphadot_c", "q_c", "qdot_c", "xi_h", "xi_gamma",
               "xi_alpha", "xi_q", "xi_V", "innovation_mean", "c_q_hat", "delta_e_avg",
               *(f"P_{a}_{b}" for i, a in enumerate(KF_NAMES) for b in KF_NAMES[i:]))
(C_H_HAT, C_GAMMA_HAT, C_ALPHA_HAT, C_B_HAT, C_G_HAT, C_C_HAT, C_Q_HAT, C_DE_M, C_V_HAT, C_PHI_M,
 C_NX, C_NXDOT, C_HG, C_HDOT_G, C_VG, C_VDOT_G, C_GAMMA_C, C_GAMMADOT_C, C_ALPHA_C, C_ALPHADOT_C,
 C_Q_C, C_QDOT_C, C_XI_H, C_XI_GAMMA, C_XI_ALPHA, C_XI_Q, C_XI_V, C_INNOVATION,
 C_CQ_HAT, C_DE_AVG) = range(30)
#: The observer covariance (packed upper triangle, :mod:`fahv.control.robust_kernels`).
C_P = 30
C_THETA = C_P + N_KF_PACKED
#: Covariance entries of the lift residual and the lift-slope error (robust-term bounds).
I_P_DD = C_P + packed_index(KF_D, KF_D)
I_P_GG = C_P + packed_index(KF_G, KF_G)

DIAG_NAMES = ("innovation_h", "q_f", "h_g_ref", "V_g_ref", "governor_h", "governor_V",
              "gamma_d", "alpha_d", "q_d", "e_h_hat", "e_gamma", "e_alpha", "e_q", "e_V_hat",
              "delta_e_0", "phi_0", "lift_residual", "F_hat_V", "F_hat_gamma", "F_hat_q",
              "g_gamma", "g_q", "g_V", "theta_norm_V", "theta_norm_gamma", "theta_norm_q",
              "moment_feedforward", "fuel_limit")
(D_INNOVATION_H, D_Q_F, D_H_G, D_V_G, D_GOVERNOR_H, D_GOVERNOR_V,
 D_GAMMA_D, D_ALPHA_D, D_Q_D, D_E_H, D_E_GAMMA, D_E_ALPHA, D_E_Q, D_E_V,
 D_DELTA_E_0, D_PHI_0, D_LIFT_RESIDUAL, D_F_HAT_V, D_F_HAT_GAMMA, D_F_HAT_Q,
 D_G_GAMMA, D_G_Q, D_G_V, D_THETA_NORM_V, D_THETA_NORM_GAMMA, D_THETA_NORM_Q,
 D_MOMENT_FF, D_FUEL_LIMIT) = range(28)

PARAMETER_NAMES = (
    "quasi_static", "passes", "method",
    "k_h", "k_gamma", "k_alpha", "k_q", "k_V", "kappa", "eb_V", "eb_gamma", "eb_alpha", "eb_q",
    "n_sigma", "kappa_gamma", "kappa_alpha", "e_h0", "k_h_max", "V_bar",
    "l_q", "w_de", "l_V", "tau_phi", "r_h",
    "kf_q_y", "kf_q_gamma", "kf_q_theta", "kf_q_d", "kf_q_g", "kf_q_b",   # Q diagonal, KF order
    "b_max", "g_max", "alpha_0", "c_0",
    "beta_V", "beta_q", "sigma_V", "sigma_gamma", "sigma_q", "dz_V", "dz_q",
    "bound_V", "bound_gamma", "bound_q", "c_max",
    "gamma_omega", "gamma_zeta", "alpha_omega", "alpha_zeta", "q_omega", "q_zeta",
    "gamma_max", "gamma_rate_max", "alpha_min", "alpha_max", "alpha_rate_max", "q_max",
    "q_rate_max",
    "notch_on", "notch_omega", "notch_zeta_num", "notch_zeta_den",
    "gov_on", "gov_omega", "gov_zeta", "hdot_max", "hddot_max", "gov_tau", "phi_margin",
    "catch_h", "catch_V",
    "phi_min", "phi_max", "de_min", "de_max",
    "alpha_omega_settled", "alpha_sd_ref", "q_engage", "V_engage",
    "consistency_time", "consistency_chi2", "kf_q_d_inflation", "inflation_max",
    "q_boost", "boost_time", "de_rate_max", "trim_on", "trim_margin", "gov_trim", "cq_max", "de_trim0", "de_scale",
    "r_hdot_inv", "moment_ff", "fuel_trim_on", "fuel_trim_margin", "e_h_large", "k_h_large",
    "gov_brake", "cq_boost", "de_avg_time", "de_move",
)
(P_QUASI_STATIC, P_PASSES, P_METHOD,
 P_K_H, P_K_GAMMA, P_K_ALPHA, P_K_Q, P_K_V, P_KAPPA, P_EB_V, P_EB_GAMMA, P_EB_ALPHA, P_EB_Q,
 P_N_SIGMA, P_KAPPA_GAMMA, P_KAPPA_ALPHA, P_E_H0, P_K_H_MAX, P_V_BAR,
 P_L_Q, P_W_DE, P_L_V, P_TAU_PHI, P_R_H,
 P_KF_Q, P_KF_Q_GAMMA, P_KF_Q_THETA, P_KF_Q_D, P_KF_Q_G, P_KF_Q_B,
 P_B_MAX, P_G_MAX, P_ALPHA_0, P_C_0,
 P_BETA_V, P_BETA_Q, P_SIGMA_V, P_SIGMA_GAMMA, P_SIGMA_Q, P_DZ_V, P_DZ_Q,
 P_BOUND_V, P_BOUND_GAMMA, P_BOUND_Q, P_C_MAX,
 P_GAMMA_OMEGA, P_GAMMA_ZETA, P_ALPHA_OMEGA, P_ALPHA_ZETA, P_Q_OMEGA, P_Q_ZETA,
 P_GAMMA_MAX, P_GAMMA_RATE_MAX, P_ALPHA_MIN, P_ALPHA_MAX, P_ALPHA_RATE_MAX, P_Q_MAX,
 P_Q_RATE_MAX,
 P_NOTCH_ON, P_NOTCH_OMEGA, P_NOTCH_ZETA_NUM, P_NOTCH_ZETA_DEN,
 P_GOV_ON, P_GOV_OMEGA, P_GOV_ZETA, P_HDOT_MAX, P_HDDOT_MAX, P_GOV_TAU, P_PHI_MARGIN,
 P_CATCH_H, P_CATCH_V,
 P_PHI_MIN, P_PHI_MAX, P_DE_MIN, P_DE_MAX,
 P_ALPHA_OMEGA_SETTLED, P_ALPHA_SD_REF, P_Q_ENGAGE, P_V_ENGAGE,
 P_CONSISTENCY_TIME, P_CONSISTENCY_CHI2, P_KF_Q_D_INFLATION, P_INFLATION_MAX,
 P_Q_BOOST, P_BOOST_TIME, P_DE_RATE_MAX, P_TRIM_ON, P_TRIM_MARGIN, P_GOV_TRIM, P_CQ_MAX, P_DE_TRIM0,
 P_DE_SCALE, P_R_HDOT_INV, P_MOMENT_FF, P_FUEL_TRIM_ON, P_FUEL_TRIM_MARGIN,
 P_E_H_LARGE, P_K_H_LARGE, P_GOV_BRAKE, P_CQ_BOOST, P_DE_AVG_TIME, P_DE_MOVE) = range(102)
N_PARAMETERS = 102
assert len(PARAMETER_NAMES) == N_PARAMETERS and len(STATE_NAMES) == C_THETA

#: Scratch layout: the covariance and a product (6 x 6 each), premises x2 (2), x3 (3), the
#: regressors phi_V, phi_gamma (M2 each), phi_q, the fuzzy kernel's scratch; the law outputs at the
#: end.
W_P, W_AP, W_X2, W_X3, W_PHI = 0, 36, 72, 74, 77


@njit(cache=True, error_model="numpy")
def _fuzzy(x, kinds, mf, rules, theta, method, phi, scratch):
    """One IT2 approximator (18), theta^T phi(x), phi written into ``phi``; ``scratch`` is the
    caller-owned scratch of the fuzzy kernel (no allocation)."""
    return it2_output(x, kinds, mf, rules, theta, method, phi, scratch)


@njit(cache=True, error_model="numpy")
def _fuzzy_outputs(V, alpha_hat, gamma_hat, xc, pc, data, work):
    """The approximators (18) of the V residual, the lift residual and the moment residual at
    x_V = x_gamma = [V, alpha_hat] and x_q = [V, alpha_hat, gamma_hat]."""
    _, kinds2, mf2, rules2, kinds3, mf3, rules3 = data
    M2 = rules2.shape[0]
    M3 = rules3.shape[0]
    method = int(pc[P_METHOD])
    x2 = work[W_X2:W_X2 + 2]
    x3 = work[W_X3:W_X3 + 3]
    x2[0] = V
    x2[1] = alpha_hat
    x3[0] = V
    x3[1] = alpha_hat
    x3[2] = gamma_hat
    o = C_THETA
    w = W_PHI
    scratch = work[w + 2 * M2 + M3:work.shape[0] - N_OUT]
    y_V = _fuzzy(x2, kinds2, mf2, rules2, xc[o:o + M2], method, work[w:w + M2], scratch)
    d_hat = _fuzzy(x2, kinds2, mf2, rules2, xc[o + M2:o + 2 * M2], method,
                   work[w + M2:w + 2 * M2], scratch)
    y_q = _fuzzy(x3, kinds3, mf3, rules3, xc[o + 2 * M2:o + 2 * M2 + M3], method,
                 work[w + 2 * M2:w + 2 * M2 + M3], scratch)
    return y_V, d_hat, y_q


@njit(cache=True, error_model="numpy")
def _notch(xc, q_m, pc, dxc):
    """Pitch rate through the bending notch (R1), its state derivative into ``dxc``."""
    if pc[P_NOTCH_ON] < 0.5:
        dxc[C_NX] = 0.0
        dxc[C_NXDOT] = 0.0
        return q_m
    w = pc[P_NOTCH_OMEGA]
    dxc[C_NX], dxc[C_NXDOT] = notch_derivatives(xc[C_NX], xc[C_NXDOT], q_m, w,
                                                pc[P_NOTCH_ZETA_DEN])
    return notch_output(xc[C_NXDOT], q_m, w, pc[P_NOTCH_ZETA_NUM], pc[P_NOTCH_ZETA_DEN])


@njit(cache=True, error_model="numpy")
def _altitude_governor(xc, r, pc, hddot_lo, hddot_hi, dxc):
    """Governed altitude reference (R6): (h_g, hdot_g, hddot_g, active); the acceleration within
    +-hddot_max and [hddot_lo, hddot_hi], what the trimmable alpha range allows (R6a)."""
    if pc[P_GOV_ON] < 0.5:
        dxc[C_HG] = r[R_HDOT_D]
        dxc[C_HDOT_G] = r[R_HDDOT_D]
        return r[R_HD], r[R_HDOT_D], r[R_HDDOT_D], 0.0
    hm = pc[P_HDOT_MAX]
    a_hi = min(pc[P_HDDOT_MAX], hddot_hi)
    a_lo = min(max(-pc[P_HDDOT_MAX], hddot_lo), a_hi)
    dxc[C_HG], dxc[C_HDOT_G], a, act = governor_axis(
        xc[C_HG], xc[C_HDOT_G], r[R_HD], r[R_HDOT_D], r[R_HDDOT_D], pc[P_GOV_OMEGA],
        pc[P_GOV_ZETA], a_lo, a_hi, -hm, hm, pc[P_GOV_TAU],
        pc[P_CATCH_H], pc[P_GOV_BRAKE] > 0.5)
    return xc[C_HG], xc[C_HDOT_G], a, act


@njit(cache=True, error_model="numpy")
def _velocity_governor(xc, r, pc, F_hat_V, g_V, dxc):
    """Governed velocity reference (R6): Vdot_g kept within F_hat_V + g_V phi for phi inside the
    fuel limits less the margin. Returns (V_g, Vdot_g, active)."""
    if pc[P_GOV_ON] < 0.5:
        dxc[C_VG] = r[R_VDOT_D]
        dxc[C_VDOT_G] = r[R_VDDOT_D]
        return r[R_VD], r[R_VDOT_D], 0.0
    lo = F_hat_V + g_V * (pc[P_PHI_MIN] + pc[P_PHI_MARGIN])
    hi = F_hat_V + g_V * (pc[P_PHI_MAX] - pc[P_PHI_MARGIN])
    dxc[C_VG], dxc[C_VDOT_G], _, act = governor_axis(
        xc[C_VG], xc[C_VDOT_G], r[R_VD], r[R_VDOT_D], r[R_VDDOT_D], pc[P_GOV_OMEGA],
        pc[P_GOV_ZETA], -math.inf, math.inf, min(lo, hi), max(lo, hi), pc[P_GOV_TAU],
        pc[P_CATCH_V], pc[P_GOV_BRAKE] > 0.5)
    return xc[C_VG], xc[C_VDOT_G], act


@njit(cache=True, error_model="numpy")
def lift_and_moment_model(qS, V, alpha_hat, gamma_hat, phi_m, delta_e, G, G_lift, sig, d_hat,
                          g_hat, pc, p_nom):
    """The laws' model at the estimates (R11): (f_V, F_hat_gamma, G_e, f_q).

    gamma' = G_e alpha + F_hat_gamma with G_e = G_lift + T cos(alpha)/(m V) + s g_hat (R9) and
    F_hat_gamma = f_gamma + T sin(alpha)/(m V) + (G - G_e) alpha + s (d_hat + g_hat (alpha -
    alpha_0)): the residuals scaled by s = qbar S/(m V) over its value at engagement (R2)."""
    f_V, f_gamma, f_q, _, _, _ = control_oriented_model_at(
        qS, V, alpha_hat, gamma_hat, phi_m, delta_e, pc[P_QUASI_STATIC] > 0.5, p_nom)
    t_term, t_slope = thrust_lift(qS, V, alpha_hat, gamma_hat, phi_m, p_nom)            # (R9)
    G_e = G_lift + t_slope + sig * g_hat
    F_hat_gamma = (f_gamma + t_term + (G - G_e) * alpha_hat
                   + sig * (d_hat + g_hat * (alpha_hat - pc[P_ALPHA_0])))
    return f_V, F_hat_gamma, G_e, f_q


@njit(cache=True, error_model="numpy")
def _trim_range(qS, V, xc, pc, p_nom, model, y_q, g_q):
    """Trimmable angle-of-attack range (R4b) and the vertical accelerations it allows (R6a):
    (alpha_lo, alpha_hi, hddot_lo, hddot_hi).

    ``model`` is :func:`lift_and_moment_model` at the elevator the predictor's servo model has
    now (R12), the laws' first pass; the moment's slope in alpha is a one-sided difference (the
    model is quadratic in alpha)."""
    alpha_hat = xc[C_ALPHA_HAT]
    lo, hi = pc[P_ALPHA_MIN], pc[P_ALPHA_MAX]
    if pc[P_TRIM_ON] < 0.5:
        return lo, hi, -math.inf, math.inf
    _, F_hat_gamma, G_e, f_q = model
    _, _, f_q_a, _, _, _ = control_oriented_model_at(qS, V, alpha_hat + TRIM_DALPHA,
                                                     xc[C_GAMMA_HAT], xc[C_PHI_M], xc[C_DE_M],
                                                     pc[P_QUASI_STATIC] > 0.5, p_nom)
    a_lo, a_hi = trim_alpha_bounds(alpha_hat, f_q + y_q, (f_q_a - f_q) / TRIM_DALPHA, g_q,
                                   pc[P_DE_MIN], pc[P_DE_MAX], pc[P_TRIM_MARGIN], lo, hi,
                                   TRIM_SLOPE_MIN)
    if pc[P_GOV_TRIM] < 0.5:
        return a_lo, a_hi, -math.inf, math.inf
    gdot = F_hat_gamma + G_e * alpha_hat
    return (a_lo, a_hi, V * (gdot + G_e * (a_lo - alpha_hat)),
            V * (gdot + G_e * (a_hi - alpha_hat)))


@njit(cache=True, error_model="numpy")
def _fuel_range(xc, pc, p_nom, g_V, de_0, g_q):
    """Fuel-ratio range that leaves the elevator its demand (R4c): (phi_lo, phi_hi).

    The thrust line's moment moves the elevator the law (40) asks for, ``de_0`` at the servo
    model's phi_m, with phi: f_q of (16) is linear in phi with the slope
    M_phi = z_T qbar S CT_phi(alpha_hat)/Iyy = z_T m g_V/Iyy (``g_V`` of (42), nominal).
    Beyond the range the thrust's moment takes elevator the pitch loop needs."""
    lo, hi = pc[P_PHI_MIN], pc[P_PHI_MAX]
    if pc[P_FUEL_TRIM_ON] < 0.5:
        return lo, hi
    M_phi = p_nom[I_ZT] * p_nom[I_M] * g_V / p_nom[I_IYY]
    return fuel_bounds(xc[C_PHI_M], de_0, M_phi, g_q, pc[P_DE_MIN], pc[P_DE_MAX],
                       pc[P_FUEL_TRIM_MARGIN], lo, hi, FUEL_SLOPE_MIN)


FUEL_SLOPE_MIN = 1e-3   # rad of trim elevator per unit phi below which the thrust does not bind
TRIM_DALPHA = 1e-3    # rad: one-sided difference of the moment model (quadratic in alpha)
TRIM_SLOPE_MIN = 0.5  # elevator per alpha below which the pitch is not unstable enough to bound


@njit(cache=True, error_model="numpy")
def _laws(qS, V, q_f, xc, pc, p_nom, h_g, hdot_g, hddot_g, y_V, d_hat, y_q, w_q, g_V, G, g_q,
          sig, G_lift, model, out):
    """Virtual controls and commands (35), (36), (38), (40), (42) at the tracking errors, with the
    compensated errors of (R5) in the cross terms; (40) and (42) solved jointly by fixed-point
    passes (drag of the elevator, moment of the thrust).

    The paper's kernels are evaluated with: the estimated states (R2), (R13); the lift slope G_e
    (R9: bending and thrust terms, plus the estimated error) in place of g_gamma; no observer
    injection term in (36) (k_o = 0: the injection carries the altitude noise); the robust-term
    bounds of (36), (38) from the observer's covariance; the altitude gain factor (R10); gamma_c
    as the exact reference part hdot_g/V plus the filtered feedback part. ``out`` receives the
    values named by the ``O_*`` indices below; V_g, Vdot_g are read from the governor states.
    ``sig`` is s of (R2), ``G_lift`` the lift slope (R9) and ``model`` the first pass's
    :func:`lift_and_moment_model` (at the servo model's elevator), all computed by the caller;
    ``w_q`` the moment not yet learnt that (40) cancels besides F_hat_q (R12d).
    """
    gamma_hat = xc[C_GAMMA_HAT]
    alpha_hat = xc[C_ALPHA_HAT]
    kap = pc[P_KAPPA]
    g_hat = xc[C_G_HAT]
    # robust-term bounds of (36), (38): the observer's 1-sigma of the lift residual, times n_sigma
    da0 = alpha_hat - pc[P_ALPHA_0]
    sd = sig * math.sqrt(max(xc[I_P_DD] + da0 * da0 * xc[I_P_GG], 0.0))
    eb_gamma = pc[P_EB_GAMMA] + pc[P_N_SIGMA] * sd
    eb_alpha = pc[P_EB_ALPHA] + pc[P_N_SIGMA] * sd
    e_h = xc[C_H_HAT] - h_g
    zb_h = e_h - xc[C_XI_H]
    # gamma_c = gamma_ref + the filtered feedback part (R4): the reference part and its derivative
    # are known exactly, so the command filter does not lag the climb
    gamma_ref = hdot_g / V
    gammadot_ref = hddot_g / V - hdot_g * xc[C_VDOT_G] / (V * V)
    gamma_c = gamma_ref + xc[C_GAMMA_C]
    gammadot_c = gammadot_ref + xc[C_GAMMADOT_C]
    e_gamma = gamma_hat - gamma_c
    zb_gamma = e_gamma - xc[C_XI_GAMMA]
    e_alpha = alpha_hat - xc[C_ALPHA_C]
    zb_alpha = e_alpha - xc[C_XI_ALPHA]
    e_q = (q_f - xc[C_B_HAT]) - xc[C_Q_C]
    zb_q = e_q - xc[C_XI_Q]
    V_g = xc[C_VG]
    e_V = xc[C_V_HAT] - V_g                  # the velocity observer's estimate (R13), not raw V
    zb_V = e_V - xc[C_XI_V]
    k_h = pc[P_K_H] * altitude_gain_factor(e_h, pc[P_E_H0], pc[P_K_H_MAX], pc[P_E_H_LARGE],
                                           pc[P_K_H_LARGE])                              # (R10)
    gamma_d = gamma_virtual(V, e_h, hdot_g, k_h)                                          # (35)
    # thrust-dependent terms (moment, lift, drag is phi-free) at the fuel flow the servo has now
    # (the predictor's lagged phi_m), the elevator's drag at the new command (R13)
    phi_m = xc[C_PHI_M]
    de_s = xc[C_DE_M]
    de_0 = 0.0
    phi_0 = 0.0
    F_hat_V = 0.0
    F_hat_gamma = 0.0
    F_hat_q = 0.0
    alpha_d = 0.0
    q_d = 0.0
    G_e = G_lift
    for k in range(int(pc[P_PASSES])):
        if k == 0:
            f_V, F_hat_gamma, G_e, f_q = model
        else:
            f_V, F_hat_gamma, G_e, f_q = lift_and_moment_model(qS, V, alpha_hat, gamma_hat,
                                                               phi_m, de_s, G, G_lift, sig,
                                                               d_hat, g_hat, pc, p_nom)
        F_hat_V = f_V + y_V
        F_hat_q = f_q + y_q
        alpha_d = alpha_virtual(e_gamma, zb_h, V, 0.0, 0.0, gammadot_c, F_hat_gamma, G_e,  # (36)
                                pc[P_K_GAMMA], 0.0, eb_gamma, pc[P_KAPPA_GAMMA], pc[P_V_BAR])
        q_d = q_virtual(e_alpha, zb_gamma, alpha_hat, xc[C_ALPHADOT_C], -F_hat_gamma, G_e,
                        pc[P_K_ALPHA], eb_alpha, pc[P_KAPPA_ALPHA])                       # (38)
        de_0 = elevator_law(e_q, zb_alpha, xc[C_QDOT_C], F_hat_q + w_q, g_q, pc[P_K_Q],
                            pc[P_EB_Q], kap)                                     # (40), (R12d)
        de_s = clip(de_0, pc[P_DE_MIN], pc[P_DE_MAX])
        f_V, _, _, _, _, _ = control_oriented_model_at(                  # drag at the new delta_e
            qS, V, alpha_hat, gamma_hat, phi_m, de_s, pc[P_QUASI_STATIC] > 0.5, p_nom)
        F_hat_V = f_V + y_V
        phi_0 = velocity_law(e_V, xc[C_VDOT_G], F_hat_V, g_V * (1.0 + xc[C_C_HAT]), pc[P_K_V],
                             pc[P_EB_V], kap)                                             # (42)
    vals = (gamma_d, alpha_d, q_d, de_0, phi_0, F_hat_V, F_hat_gamma, F_hat_q, e_h, e_gamma,
            e_alpha, e_q, e_V, zb_h, zb_gamma, zb_alpha, zb_q, zb_V, G_e, gamma_ref, sig)
    for i in range(N_OUT):
        out[i] = vals[i]


(O_GAMMA_D, O_ALPHA_D, O_Q_D, O_DE_0, O_PHI_0, O_F_HAT_V, O_F_HAT_GAMMA, O_F_HAT_Q, O_E_H,
 O_E_GAMMA, O_E_ALPHA, O_E_Q, O_E_V, O_ZB_H, O_ZB_GAMMA, O_ZB_ALPHA, O_ZB_Q, O_ZB_V,
 O_G_E, O_GAMMA_REF, O_SIGMA) = range(21)
N_OUT = 21


@njit(cache=True, error_model="numpy")
def _project(x, bound, dx):
    """dx, or 0 where x is on the bound |x| = ``bound`` and dx points outward (R8)."""
    if (x >= bound and dx > 0.0) or (x <= -bound and dx < 0.0):
        return 0.0
    return dx


@njit(cache=True, error_model="numpy")
def _observer(xc, y, V, q_f, F_hat_gamma, G, sig, pc, work, dxc):
    """Observer (R2)-(R2b) and its covariance (R3)-(R3b) into ``dxc``; returns the lift
    residual's learning term (its gain times the innovations).

    ``G`` is the modelled lift slope (nominal plus the estimated error g_hat), ``F_hat_gamma``
    the rest of the modelled flight-path rate."""
    P = work[W_P:W_P + N_KF * N_KF].reshape((N_KF, N_KF))
    AP = work[W_AP:W_AP + N_KF * N_KF].reshape((N_KF, N_KF))
    unpack_covariance(xc[C_P:C_P + N_KF_PACKED], P)
    r_y = pc[P_R_H] / (V * V)
    alpha_hat = xc[C_ALPHA_HAT]
    (dxc[C_H_HAT], dxc[C_GAMMA_HAT], dxc[C_ALPHA_HAT], db, e, L_d, L_g) = altitude_observer(
        y[S_H], xc[C_H_HAT], xc[C_GAMMA_HAT], alpha_hat, xc[C_B_HAT], V, q_f,
        F_hat_gamma + G * alpha_hat, P, r_y)
    dd = L_d * e
    dg = L_g * e
    riccati_derivative(P, G, sig, alpha_hat - pc[P_ALPHA_0], pc[P_KF_Q:P_KF_Q + N_KF], r_y, AP,
                       dxc[C_P:C_P + N_KF_PACKED])
    if pc[P_R_HDOT_INV] > 0.0:                                                         # (R2b)
        w_z = pc[P_R_HDOT_INV] * V * V
        zh, zg, za, zb, zd, zl = vertical_velocity_injection(y[S_HDOT], xc[C_GAMMA_HAT], V, P,
                                                             w_z)
        dxc[C_H_HAT] += zh
        dxc[C_GAMMA_HAT] += zg
        dxc[C_ALPHA_HAT] += za
        db += zb
        dd += zd
        dg += zl
        riccati_vertical_velocity(P, w_z, dxc[C_P:C_P + N_KF_PACKED])                 # (R3b)
    dxc[C_INNOVATION], excess = innovation_consistency(
        xc[C_INNOVATION], y[S_H] - xc[C_H_HAT], V * V * P[KF_Y, KF_Y], pc[P_R_H],
        pc[P_CONSISTENCY_TIME], pc[P_CONSISTENCY_CHI2], pc[P_INFLATION_MAX])
    dxc[I_P_DD] += pc[P_KF_Q_D_INFLATION] * excess                                    # (R3a)
    dxc[C_B_HAT] = _project(xc[C_B_HAT], pc[P_B_MAX], db)
    dxc[C_G_HAT] = _project(xc[C_G_HAT], pc[P_G_MAX], dg)
    return dd


@njit(cache=True, error_model="numpy")
def _command_filters(xc, pc, gamma_d, gamma_ref, alpha_d, q_d, alpha_lo, alpha_hi, dxc):
    """Limited command filters (R4) of the feedback part of gamma_d, of alpha_d (its bandwidth
    scheduled by (R4a), its limits [alpha_lo, alpha_hi] the trimmable range (R4b)) and of q_d:
    the protection limits (on the whole gamma_c = gamma_ref + filtered feedback)."""
    w_alpha = alpha_filter_omega(xc[I_P_DD], pc[P_ALPHA_OMEGA], pc[P_ALPHA_OMEGA_SETTLED],
                                 pc[P_ALPHA_SD_REF])
    gm = pc[P_GAMMA_MAX]
    dxc[C_GAMMA_C], dxc[C_GAMMADOT_C] = limited_command_filter(
        xc[C_GAMMA_C], xc[C_GAMMADOT_C], gamma_d - gamma_ref, pc[P_GAMMA_OMEGA], pc[P_GAMMA_ZETA],
        -gm - gamma_ref, gm - gamma_ref, pc[P_GAMMA_RATE_MAX])
    dxc[C_ALPHA_C], dxc[C_ALPHADOT_C] = limited_command_filter(
        xc[C_ALPHA_C], xc[C_ALPHADOT_C], alpha_d, w_alpha, pc[P_ALPHA_ZETA],
        alpha_lo, alpha_hi, pc[P_ALPHA_RATE_MAX])
    dxc[C_Q_C], dxc[C_QDOT_C] = limited_command_filter(
        xc[C_Q_C], xc[C_QDOT_C], q_d, pc[P_Q_OMEGA], pc[P_Q_ZETA], -pc[P_Q_MAX], pc[P_Q_MAX],
        pc[P_Q_RATE_MAX])


@njit(cache=True, error_model="numpy")
def _compensation(xc, pc, V, G, g_q, g_V, o, phi_s, dxc):
    """Compensating signals (R5) of the h, gamma, alpha, q and V steps; ``phi_s`` the fuel
    command within its range."""
    de_s = clip(o[O_DE_0], pc[P_DE_MIN], pc[P_DE_MAX])
    dxc[C_XI_H] = compensation_derivative(pc[P_K_H], xc[C_XI_H], V, xc[C_GAMMA_C],
                                          o[O_GAMMA_D] - o[O_GAMMA_REF], xc[C_XI_GAMMA])
    dxc[C_XI_GAMMA] = compensation_derivative(pc[P_K_GAMMA], xc[C_XI_GAMMA], G, xc[C_ALPHA_C],
                                              o[O_ALPHA_D], xc[C_XI_ALPHA])
    dxc[C_XI_ALPHA] = compensation_derivative(pc[P_K_ALPHA], xc[C_XI_ALPHA], 1.0, xc[C_Q_C],
                                              o[O_Q_D], xc[C_XI_Q])
    dxc[C_XI_Q] = compensation_derivative(pc[P_K_Q], xc[C_XI_Q], g_q, de_s, o[O_DE_0], 0.0)
    dxc[C_XI_V] = compensation_derivative(pc[P_K_V], xc[C_XI_V], g_V, phi_s, o[O_PHI_0], 0.0)


@njit(cache=True, error_model="numpy")
def _pitch_predictor(xc, q_f, F_hat_q, g_q, de_s, l_q, pc, dxc):
    """Pitch-rate predictor (R12) with the injection ``l_q`` (R12a) into ``dxc``; returns its
    prediction error (rad/s)."""
    e = (q_f - xc[C_B_HAT]) - xc[C_Q_HAT]
    dxc[C_Q_HAT], dxc[C_DE_M] = pitch_rate_predictor(xc[C_Q_HAT], xc[C_DE_M], e, F_hat_q, g_q,
                                                     de_s, l_q, pc[P_W_DE], pc[P_DE_RATE_MAX])
    return e


@njit(cache=True, error_model="numpy")
def _effectiveness_gain(xc, pc, beta_q, boost, dxc):
    """Learning gain of the elevator effectiveness c_q (R12c) from the moment residual's
    ``beta_q`` of (R12a)-(R12b): without the boost unless ``elevator_boost`` (c_q is a gain of
    the rate-limited pitch loop), and in proportion to how far the servo model's elevator has
    moved from its recent average (c_q is observable only from a change of deflection: held at
    one, it trades with the moment residual and drifts). Writes the average's derivative."""
    dxc[C_DE_AVG] = (xc[C_DE_M] - xc[C_DE_AVG]) / pc[P_DE_AVG_TIME]
    beta_c = beta_q if pc[P_CQ_BOOST] > 0.5 else beta_q / (boost * boost)
    if pc[P_DE_MOVE] > 0.0:
        beta_c *= min(1.0, abs(xc[C_DE_M] - xc[C_DE_AVG]) / pc[P_DE_MOVE])
    return beta_c


@njit(cache=True, error_model="numpy")
def _adaptation(xc, work, pc, e_pred_V, beta_V, e_pred_q, beta_q, beta_c, lift_drive, phi_s,
                g_V, g_q, M2, M3, dxc):
    """Adaptive laws (R7)-(R8): theta_V and the thrust-effectiveness error c_hat on the velocity
    prediction error (R13) (one normalized regressor [phi_V, phi_s]), theta_gamma (the lift
    residual) on the observer's innovations times its gains (``lift_drive``), theta_q (the moment
    residual) on the pitch-rate prediction error (R12); ``beta_V``, ``beta_q`` the gains
    scheduled by (R12a), (R12b), ``beta_c`` the elevator effectiveness's (R12c). Prediction
    errors measure the model's error, not a loop's lag behind a fast command."""
    o = C_THETA
    w = W_PHI
    eV = dead_zone(e_pred_V, pc[P_DZ_V])
    extra = phi_s * phi_s if pc[P_C_MAX] > 0.0 else 0.0
    n = projected_law(xc[o:o + M2], work[w:w + M2], eV, beta_V, pc[P_SIGMA_V],
                      pc[P_BOUND_V], extra, dxc[o:o + M2])
    dc = beta_V * eV * phi_s / (g_V * n) if extra > 0.0 else 0.0
    dxc[C_C_HAT] = _project(xc[C_C_HAT], pc[P_C_MAX], dc - pc[P_SIGMA_V] * xc[C_C_HAT])
    projected_law(xc[o + M2:o + 2 * M2], work[w + M2:w + 2 * M2], lift_drive, 1.0,
                  pc[P_SIGMA_GAMMA], pc[P_BOUND_GAMMA], 0.0, dxc[o + M2:o + 2 * M2])
    # moment residual and the elevator effectiveness error (R12c): one normalized regressor
    # [phi_q, x] with x = (delta_e_m - delta_e_0)/scale, the servo model's move from the trim
    eq = dead_zone(e_pred_q, pc[P_DZ_Q])
    x = (xc[C_DE_M] - pc[P_DE_TRIM0]) / pc[P_DE_SCALE] if pc[P_CQ_MAX] > 0.0 else 0.0
    n = projected_law(xc[o + 2 * M2:o + 2 * M2 + M3], work[w + 2 * M2:w + 2 * M2 + M3], eq,
                      beta_q, pc[P_SIGMA_Q], pc[P_BOUND_Q], x * x, dxc[o + 2 * M2:o + 2 * M2 + M3])
    dcq = beta_c * eq * x / (g_q * pc[P_DE_SCALE] * n) if pc[P_CQ_MAX] > 0.0 else 0.0
    dxc[C_CQ_HAT] = _project(xc[C_CQ_HAT], pc[P_CQ_MAX], dcq - pc[P_SIGMA_Q] * xc[C_CQ_HAT])


@njit(cache=True, error_model="numpy")
def _write_diag(diag, xc, e_obs, q_f, h_g, act_h, act_V, o, d_hat, G, g_q, g_V, M2, M3):
    diag[D_INNOVATION_H] = e_obs
    diag[D_Q_F] = q_f
    diag[D_H_G] = h_g
    diag[D_V_G] = xc[C_VG]
    diag[D_GOVERNOR_H] = act_h
    diag[D_GOVERNOR_V] = act_V
    diag[D_GAMMA_D] = o[O_GAMMA_D]
    diag[D_ALPHA_D] = o[O_ALPHA_D]
    diag[D_Q_D] = o[O_Q_D]
    diag[D_E_H] = o[O_E_H]
    diag[D_E_GAMMA] = o[O_E_GAMMA]
    diag[D_E_ALPHA] = o[O_E_ALPHA]
    diag[D_E_Q] = o[O_E_Q]
    diag[D_E_V] = o[O_E_V]
    diag[D_DELTA_E_0] = o[O_DE_0]
    diag[D_PHI_0] = o[O_PHI_0]
    diag[D_LIFT_RESIDUAL] = d_hat
    diag[D_F_HAT_V] = o[O_F_HAT_V]
    diag[D_F_HAT_GAMMA] = o[O_F_HAT_GAMMA]
    diag[D_F_HAT_Q] = o[O_F_HAT_Q]
    diag[D_G_GAMMA] = G
    diag[D_G_Q] = g_q
    diag[D_G_V] = g_V
    c = C_THETA
    diag[D_THETA_NORM_V] = weight_norm(xc[c:c + M2])
    diag[D_THETA_NORM_GAMMA] = weight_norm(xc[c + M2:c + 2 * M2])
    diag[D_THETA_NORM_Q] = weight_norm(xc[c + 2 * M2:c + 2 * M2 + M3])


@njit(cache=True, error_model="numpy")
def robust_step(t, xc, y, r, pc, data, work, u, dxc, diag):
    """The robust controller kernel (contract of :mod:`fahv.control.base`).

    Notch (R1), observer (R2)-(R3b), governor (R6), the laws (35)-(42) at the governed references
    (with the moment feedforward (R12d) if on), limited command filters (R4), compensating
    signals (R5), adaptive laws (R7)-(R8). The elevator command is returned as computed and the
    fuel command within the range (R4c) if on (the actuators apply their limits); the compensating
    signals account for the limits.
    """
    p_nom = data[0]
    M2 = data[3].shape[0]
    M3 = data[6].shape[0]
    V = y[S_V]
    q_f = _notch(xc, y[S_Q], pc, dxc)
    gamma_hat = xc[C_GAMMA_HAT]
    alpha_hat = xc[C_ALPHA_HAT]
    qS = dynamic_pressure_area(V, xc[C_H_HAT], p_nom)
    g_V, G, g_q_nom = control_gains_at(qS, V, alpha_hat, p_nom)
    y_V, d_hat, y_q = _fuzzy_outputs(V, alpha_hat, gamma_hat, xc, pc, data, work)
    # elevator effectiveness error (R12c): g_q (1 + c_q) delta_e, the offset at the engagement trim
    # moved into the moment residual, so c_q = 0 leaves the model unchanged there
    g_q = g_q_nom * (1.0 + xc[C_CQ_HAT])
    y_q = y_q - xc[C_CQ_HAT] * g_q_nom * pc[P_DE_TRIM0]
    sig = qS / (p_nom[I_M] * V) / pc[P_C_0]
    G_lift = lift_slope(qS, V, alpha_hat, 0.0, pc[P_QUASI_STATIC] > 0.5, p_nom)         # (R9)
    # the laws' model at the servo model's elevator: the first fixed-point pass and (R4b)
    model = lift_and_moment_model(qS, V, alpha_hat, gamma_hat, xc[C_PHI_M], xc[C_DE_M], G,
                                  G_lift, sig, d_hat, xc[C_G_HAT], pc, p_nom)
    boost = engagement_boost(t, pc[P_Q_BOOST], pc[P_BOOST_TIME])                         # (R12b)
    l_q, beta_q = predictor_gains(xc[I_P_DD], pc[P_ALPHA_SD_REF], pc[P_L_Q], pc[P_BETA_Q],
                                  pc[P_Q_ENGAGE], boost)                                 # (R12a)
    beta_c = _effectiveness_gain(xc, pc, beta_q, boost, dxc)                             # (R12c)
    # the predictor's injection: the moment the model does not explain yet (R12d)
    w_q = l_q * ((q_f - xc[C_B_HAT]) - xc[C_Q_HAT]) if pc[P_MOMENT_FF] > 0.5 else 0.0
    alpha_lo, alpha_hi, hddot_lo, hddot_hi = _trim_range(qS, V, xc, pc, p_nom, model, y_q + w_q,
                                                         g_q)                        # (R4b)
    h_g, hdot_g, hddot_g, act_h = _altitude_governor(xc, r, pc, hddot_lo, hddot_hi, dxc)
    o = work[work.shape[0] - N_OUT:]
    _laws(qS, V, q_f, xc, pc, p_nom, h_g, hdot_g, hddot_g, y_V, d_hat, y_q, w_q, g_V, G, g_q,
          sig, G_lift, model, o)
    phi_lo, phi_hi = _fuel_range(xc, pc, p_nom, g_V, o[O_DE_0], g_q)                    # (R4c)
    _, _, act_V = _velocity_governor(xc, r, pc, o[O_F_HAT_V], g_V * (1.0 + xc[C_C_HAT]), dxc)
    phi_s = clip(o[O_PHI_0], phi_lo, phi_hi)
    u[0] = phi_s if pc[P_FUEL_TRIM_ON] > 0.5 else o[O_PHI_0]
    u[1] = o[O_DE_0]
    G = o[O_G_E]
    lift_drive = _observer(xc, y, V, q_f, o[O_F_HAT_GAMMA], G, o[O_SIGMA], pc, work, dxc)
    _command_filters(xc, pc, o[O_GAMMA_D], o[O_GAMMA_REF], o[O_ALPHA_D], o[O_Q_D], alpha_lo,
                     alpha_hi, dxc)
    _compensation(xc, pc, V, G, g_q, g_V, o, phi_s, dxc)
    l_V, beta_V = predictor_gains(xc[I_P_DD], pc[P_ALPHA_SD_REF], pc[P_L_V], pc[P_BETA_V],
                                  pc[P_V_ENGAGE])                                        # (R12a)
    dxc[C_V_HAT], dxc[C_PHI_M] = velocity_observer(
        V, xc[C_V_HAT], xc[C_PHI_M], o[O_F_HAT_V], g_V * (1.0 + xc[C_C_HAT]), phi_s, l_V,
        pc[P_TAU_PHI])                                                                   # (R13)
    e_pred_q = _pitch_predictor(xc, q_f, o[O_F_HAT_Q], g_q, clip(o[O_DE_0], pc[P_DE_MIN],
                                                                   pc[P_DE_MAX]), l_q, pc, dxc)
    _adaptation(xc, work, pc, V - xc[C_V_HAT], beta_V, e_pred_q, beta_q, beta_c, lift_drive,
                phi_s, g_V, g_q_nom, M2, M3, dxc)
    if diag.shape[0] > 0:
        _write_diag(diag, xc, y[S_H] - xc[C_H_HAT], q_f, h_g, act_h, act_V, o, d_hat, G, g_q, g_V,
                    M2, M3)
        diag[D_MOMENT_FF] = w_q
        diag[D_FUEL_LIMIT] = phi_hi


@njit(cache=True, error_model="numpy")
def init_command_filters(xc, y, r, pc, data, work):
    """Start each command filter at its own input at t = 0 with zero derivative (gamma_d first,
    then alpha_d with gamma_c = gamma_d, then q_d with alpha_c = alpha_d)."""
    dxc = np.zeros(xc.shape[0])
    u = np.zeros(2)
    diag = np.zeros(len(DIAG_NAMES))
    xc[C_GAMMADOT_C] = 0.0
    xc[C_ALPHADOT_C] = 0.0
    xc[C_QDOT_C] = 0.0
    robust_step(0.0, xc, y, r, pc, data, work, u, dxc, diag)
    xc[C_GAMMA_C] = diag[D_GAMMA_D] - r[R_HDOT_D] / y[S_V]
    robust_step(0.0, xc, y, r, pc, data, work, u, dxc, diag)
    xc[C_ALPHA_C] = diag[D_ALPHA_D]
    robust_step(0.0, xc, y, r, pc, data, work, u, dxc, diag)
    xc[C_Q_C] = diag[D_Q_D]


class RobustController(ControllerBlock):
    """The ``robust`` controller (ours, not the paper's): module docstring and docs/robust.md.

    Parameters
    ----------
    settings : RobustSettings, optional
        Default: the shipped ``robust`` preset (``data/presets/robust.toml``).

    Attributes
    ----------
    exact_altitude_design : bool
        True for the copy :meth:`for_profile` builds with the exact-altitude observer (R3c).
    """

    kernel = robust_step
    state_names = STATE_NAMES
    diag_names = DIAG_NAMES
    estimates = {"alpha_hat": C_ALPHA_HAT, "gamma_hat": C_GAMMA_HAT}
    stored_states = C_THETA

    def __init__(self, settings: RobustSettings | None = None) -> None:
        self.settings = settings if settings is not None else load_robust("robust")
        self.name = self.settings.name
        self.exact_altitude_design = False

    def for_profile(self, profile) -> RobustController:
        """This block, or a copy with the exact-altitude observer (R3c) when the settings enable
        it and ``profile``'s altitude sensor has neither noise nor quantisation."""
        s = self.settings
        if self.exact_altitude_design or not s.exact_altitude.applies_to(profile.sensors.h):
            return self
        block = RobustController(s.exact_altitude_settings())
        block.exact_altitude_design = True
        return block

    def premise_arrays(self) -> tuple:
        """Packed fuzzy premises ``(kinds2, mf2, rules2, kinds3, mf3, rules3)`` of
        x_V = x_gamma = [V, alpha_hat] and x_q = [V, alpha_hat, gamma_hat]."""
        from fahv.control.fuzzy_backstepping import premise_grids

        return premise_grids(self.settings.fuzzy)

    def parameter_array(self, envelope, k_ec: float, G0: float = 0.2, alpha_0: float = 0.0,
                        c_0: float = 0.03, de_trim0: float = 0.0) -> np.ndarray:
        """The kernel's parameters (:data:`PARAMETER_NAMES`), angles in rad.

        ``G0`` is the nominal lift slope (R9) at engagement (1/s) that scales the lift-slope
        error, ``alpha_0`` the angle of attack at engagement (the regressor's origin) and ``c_0``
        the value of qbar S/(m V) there (1/s), the scale of the lift residuals."""
        from fahv.control.fuzzy_backstepping import controller_limits

        s = self.settings
        g, ob, a, fl, pr, nt, gv = (s.gains, s.observer, s.adaptation, s.filters, s.protection,
                                    s.notch, s.governor)
        de_lo, de_hi = controller_limits(envelope, k_ec)
        rad = math.radians
        values = {
            "quasi_static": float(s.quasi_static_bending), "passes": float(s.fixed_point_passes),
            "method": float(method_code(s.fuzzy.type_reduction)),
            "k_h": g.k_h, "k_gamma": g.k_gamma, "k_alpha": g.k_alpha, "k_q": g.k_q, "k_V": g.k_V,
            "kappa": g.kappa, "eb_V": g.eb_V, "eb_gamma": g.eb_gamma, "eb_alpha": g.eb_alpha,
            "eb_q": g.eb_q, "V_bar": g.V_bar, "n_sigma": g.n_sigma,
            "kappa_gamma": g.kappa_gamma, "kappa_alpha": g.kappa_alpha,
            "e_h0": g.altitude_error_scale, "k_h_max": g.altitude_gain_max,
            "e_h_large": g.altitude_error_large, "k_h_large": g.altitude_gain_large,
            "l_q": ob.pitch_rate_gain, "w_de": ob.elevator_bandwidth,
            "l_V": ob.velocity_gain, "tau_phi": ob.fuel_time_constant,
            "r_h": ob.altitude_noise ** 2 * ob.sample_time,
            "kf_q_y": 0.0, "kf_q_gamma": 0.0,
            "kf_q_theta": rad(ob.gyro_noise_deg) ** 2 * ob.sample_time, "kf_q_d": ob.lift_walk ** 2,
            "kf_q_g": (ob.lift_slope_walk * G0) ** 2 if ob.estimate_lift_slope else 0.0,
            "kf_q_b": rad(ob.bias_walk_deg) ** 2 if ob.estimate_bias else 0.0,
            "b_max": rad(ob.bias_bound_deg), "g_max": ob.lift_slope_bound * G0,
            "alpha_0": alpha_0, "c_0": c_0,
            "beta_V": a.beta_V, "beta_q": a.beta_q, "sigma_V": a.sigma_V,
            "sigma_gamma": a.sigma_gamma, "sigma_q": a.sigma_q, "dz_V": a.dead_zone_V,
            "dz_q": a.dead_zone_q, "bound_V": a.bound_V, "bound_gamma": a.bound_gamma,
            "bound_q": a.bound_q,
            "c_max": a.bound_thrust if a.thrust_effectiveness else 0.0,
            "gamma_omega": fl.gamma_omega, "gamma_zeta": fl.gamma_zeta,
            "alpha_omega": fl.alpha_omega, "alpha_zeta": fl.alpha_zeta, "q_omega": fl.q_omega,
            "q_zeta": fl.q_zeta,
            "gamma_max": rad(pr.gamma_max_deg), "gamma_rate_max": rad(pr.gamma_rate_max_deg),
            "alpha_min": rad(pr.alpha_min_deg), "alpha_max": rad(pr.alpha_max_deg),
            "alpha_rate_max": rad(pr.alpha_rate_max_deg), "q_max": rad(pr.q_max_deg),
            "q_rate_max": rad(pr.q_rate_max_deg),
            "notch_on": float(nt.enabled), "notch_omega": nt.omega,
            "notch_zeta_num": nt.zeta_num, "notch_zeta_den": nt.zeta_den,
            "gov_on": float(gv.enabled), "gov_omega": gv.omega, "gov_zeta": gv.zeta,
            "hdot_max": gv.hdot_max, "hddot_max": gv.hddot_max, "gov_tau": gv.rate_tau,
            "phi_margin": gv.phi_margin, "catch_h": gv.catch_up_h, "catch_V": gv.catch_up_V,
            "phi_min": envelope.phi_act_min, "phi_max": envelope.phi_act_max,
            "de_min": de_lo, "de_max": de_hi,
            "alpha_omega_settled": fl.alpha_omega_settled, "alpha_sd_ref": fl.alpha_sd_ref,
            "q_engage": ob.pitch_rate_engagement, "V_engage": ob.velocity_engagement,
            "consistency_time": ob.consistency_time,
            "consistency_chi2": ob.consistency_threshold ** 2,
            "kf_q_d_inflation": ob.inflation_walk ** 2, "inflation_max": ob.inflation_max,
            "q_boost": ob.pitch_rate_boost, "boost_time": ob.boost_time,
            "de_rate_max": rad(ob.elevator_rate_limit_deg),
            "trim_on": float(pr.trim_protection), "trim_margin": rad(pr.trim_margin_deg),
            "gov_trim": float(gv.trim_bound),
            "gov_brake": float(gv.braking),
            "cq_max": a.bound_elevator if a.elevator_effectiveness else 0.0,
            "de_trim0": de_trim0, "de_scale": rad(a.elevator_scale_deg),
            "r_hdot_inv": (1.0 / (ob.vertical_velocity_noise ** 2 * ob.sample_time)
                           if ob.vertical_velocity else 0.0),
            "moment_ff": float(ob.moment_feedforward),
            "fuel_trim_on": float(pr.fuel_protection),
            "fuel_trim_margin": rad(pr.fuel_margin_deg),
            "cq_boost": float(a.elevator_boost),
            "de_avg_time": a.elevator_average_time, "de_move": rad(a.elevator_move_deg),
        }
        assert set(values) == set(PARAMETER_NAMES)
        return np.array([values[n] for n in PARAMETER_NAMES], dtype=float)

    def work_size(self, fz: tuple) -> int:
        """Scratch length: covariance, premises, regressors, the fuzzy kernel's scratch and the law
        outputs."""
        M2, M3 = fz[2].shape[0], fz[5].shape[0]
        fuzzy = max(it2_work_size(fz[0], fz[2]), it2_work_size(fz[3], fz[5]))
        return W_PHI + 2 * M2 + M3 + fuzzy + N_OUT

    def build(self, vehicle, scenario, envelope, y0, r0, u0) -> ControllerArrays:
        """Parameters, premises and the initial state.

        h_hat(0) is the measured altitude, gamma_hat(0) = 0 (the flight starts level),
        alpha_hat(0) the nominal level trim at the measured V and h, the bias estimate and all
        weights 0 (the nominal model is known: a random start only adds error), the notch at rest
        on q(0), the governor on the reference and the command filters at their inputs.
        """
        from fahv.vehicle.trim import trim_level

        fz = self.premise_arrays()
        M2, M3 = fz[2].shape[0], fz[5].shape[0]
        p_nom = vehicle.to_array()
        y0 = np.asarray(y0, float)
        trim = trim_level(y0[S_V], y0[S_H], vehicle)
        qS0 = dynamic_pressure_area(y0[S_V], y0[S_H], p_nom)
        G0 = (lift_slope(qS0, y0[S_V], trim.alpha, trim.delta_e, self.settings.quasi_static_bending,
                         p_nom) + thrust_lift(qS0, y0[S_V], trim.alpha, 0.0, trim.phi, p_nom)[1])
        pc = self.parameter_array(envelope, vehicle.k_ec, G0, trim.alpha,
                                  qS0 / (vehicle["m"] * y0[S_V]), trim.delta_e)
        p_nom.setflags(write=False)
        data = (p_nom, *fz)
        r0 = np.asarray(r0, float)
        xc = np.zeros(C_THETA + 2 * M2 + M3)
        xc[C_H_HAT] = y0[S_H]
        xc[C_ALPHA_HAT] = trim.alpha
        w = self.settings.notch.omega
        xc[C_NX] = y0[S_Q] / (w * w)
        xc[C_HG], xc[C_HDOT_G] = r0[R_HD], r0[R_HDOT_D]
        xc[C_VG], xc[C_VDOT_G] = r0[R_VD], r0[R_VDOT_D]
        xc[C_P:C_P + N_KF_PACKED] = self.initial_covariance(y0[S_V], G0)
        xc[C_Q_HAT] = y0[S_Q]
        xc[C_V_HAT] = y0[S_V]
        xc[C_PHI_M] = u0[0]
        xc[C_DE_M] = u0[1]
        xc[C_DE_AVG] = u0[1]
        n_work = self.work_size(fz)
        init_command_filters(xc, y0, r0, pc, data, np.zeros(n_work))
        self.theta_sizes = (M2, M2, M3)
        return ControllerArrays(params=pc, data=data, x0=xc, n_work=n_work)

    def initial_covariance(self, V: float, G0: float) -> np.ndarray:
        """Packed initial covariance of the observer: diagonal, from the ``observer`` settings
        (``G0`` the nominal lift slope at engagement, 1/s)."""
        ob = self.settings.observer
        rad = math.radians
        diag = {KF_Y: ob.initial_altitude / V, KF_GAMMA: rad(ob.initial_gamma_deg),
                KF_THETA: rad(ob.initial_alpha_deg), KF_D: ob.initial_lift,
                KF_G: ob.initial_lift_slope * G0 if ob.estimate_lift_slope else 0.0,
                KF_B: rad(ob.initial_bias_deg) if ob.estimate_bias else 0.0}
        out = np.zeros(N_KF_PACKED)
        for k, sd in diag.items():
            out[packed_index(k, k)] = sd * sd
        return out

    def eigenvalues(self) -> list[complex]:
        """Poles of the controller's own linear dynamics: notch, command filters, observer
        (triple -omega, -omega_bias), compensating signals (-k_i) and governor."""
        s = self.settings
        out: list[complex] = []
        f = s.filters
        pairs = [(f.gamma_omega, f.gamma_zeta), (f.alpha_omega, f.alpha_zeta),
                 (f.alpha_omega_settled, f.alpha_zeta),
                 (f.q_omega, f.q_zeta), (s.governor.omega, s.governor.zeta)]
        if s.notch.enabled:
            pairs.append((s.notch.omega, s.notch.zeta_den))
        for w, z in pairs:
            out.extend(complex(v) for v in np.roots([1.0, 2.0 * z * w, w * w]))
        g = s.gains
        out.extend(complex(-k) for k in (g.k_h, g.k_gamma, g.k_alpha, g.k_q, g.k_V))
        ob = s.observer
        out.extend([complex(-ob.pitch_rate_gain),
                    complex(-ob.pitch_rate_gain * ob.pitch_rate_engagement),
                    complex(-ob.pitch_rate_gain * ob.pitch_rate_engagement
                            * ob.pitch_rate_boost),
                    complex(-ob.elevator_bandwidth),
                    complex(-ob.velocity_gain),
                    complex(-ob.velocity_gain * ob.velocity_engagement),
                    complex(-1.0 / ob.fuel_time_constant)])
        # the observer's fastest pole at engagement: the innovation of h_hat (and of hdot, R2b)
        out.append(complex(-(ob.initial_altitude / ob.altitude_noise) ** 2 / ob.sample_time))
        if ob.vertical_velocity:
            out.append(complex(-ob.vertical_velocity_rate(VERTICAL_VELOCITY_CHECK_SPEED)))
        return out

    def describe(self) -> dict:
        """The settings as plain data, marked as ours."""
        d = to_mapping(self.settings)
        d["controller"] = "robust (ours, not the paper's)"
        d["altitude_filter"] = ("exact-altitude design (R3c)" if self.exact_altitude_design
                                else "observer table")
        return d


register_preset("robust", lambda: RobustController(load_robust("robust")))
register_preset("robust-ins", lambda: RobustController(load_robust("robust-ins")))
