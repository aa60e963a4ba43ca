"""Control-oriented model (12)-(16), nominal coefficients, ganged canard (docs/controller.md).

These kernels give the known parts f_k, g_k of the control-oriented model, evaluated at the
measured V, h and the estimates alpha_hat, gamma_hat. The parameter array is always the
**nominal** set: the controller never sees the truth model's perturbation.
"""

from __future__ import annotations

from numba import njit

from fahv.vehicle.forces import dynamic_pressure, thrust_coefficients
from fahv.vehicle.parameters import (
    I_CBAR, I_CD_0, I_CD_A, I_CD_A2, I_CD_DC, I_CD_DC2, I_CD_DE, I_CD_DE2, I_CD_ETA, I_CL_0,
    I_CL_A, I_CL_DC, I_CL_DE, I_CL_ETA, I_CM_0, I_CM_A, I_CM_A2, I_CM_DC, I_CM_DE, I_CM_ETA,
    I_CT_ETA, I_G, I_IYY, I_K_EC, I_M, I_N_0, I_N_A, I_N_A2, I_N_DC, I_N_DE, I_N_ETA, I_OMEGA, I_S,
    I_ZT,
)

__all__ = ["quasi_static_eta", "control_oriented_model", "control_gains", "control_oriented_model_at",
           "control_gains_at", "dynamic_pressure_area", "model_coefficients",
           "model_from_coefficients"]


@njit(cache=True)
def quasi_static_eta(qS, alpha_hat, delta_e, delta_c, p):
    """Static bending deflection eta_qs from the nominal generalized forces (docs/controller.md).

    Solves omega_i^2 eta_i = qbar S (N_a2_i alpha^2 + N_a_i alpha + N_de_i delta_e + N_dc_i delta_c
    + N_0_i + N_eta_i . eta), a 3 x 3 linear system (Cramer's rule), for (eta1, eta2, eta3).
    """
    a2 = alpha_hat * alpha_hat
    r0 = qS * (p[I_N_A2] * a2 + p[I_N_A] * alpha_hat + p[I_N_DE] * delta_e + p[I_N_DC] * delta_c
               + p[I_N_0])
    r1 = qS * (p[I_N_A2 + 1] * a2 + p[I_N_A + 1] * alpha_hat + p[I_N_DE + 1] * delta_e
               + p[I_N_DC + 1] * delta_c + p[I_N_0 + 1])
    r2 = qS * (p[I_N_A2 + 2] * a2 + p[I_N_A + 2] * alpha_hat + p[I_N_DE + 2] * delta_e
               + p[I_N_DC + 2] * delta_c + p[I_N_0 + 2])
    # K = diag(omega^2) - qS N_eta
    k00 = p[I_OMEGA] ** 2 - qS * p[I_N_ETA]
    k01 = -qS * p[I_N_ETA + 1]
    k02 = -qS * p[I_N_ETA + 2]
    k10 = -qS * p[I_N_ETA + 3]
    k11 = p[I_OMEGA + 1] ** 2 - qS * p[I_N_ETA + 4]
    k12 = -qS * p[I_N_ETA + 5]
    k20 = -qS * p[I_N_ETA + 6]
    k21 = -qS * p[I_N_ETA + 7]
    k22 = p[I_OMEGA + 2] ** 2 - qS * p[I_N_ETA + 8]
    det = k00 * (k11 * k22 - k12 * k21) - k01 * (k10 * k22 - k12 * k20) + k02 * (k10 * k21 - k11 * k20)
    e0 = (r0 * (k11 * k22 - k12 * k21) - k01 * (r1 * k22 - k12 * r2) + k02 * (r1 * k21 - k11 * r2)) / det
    e1 = (k00 * (r1 * k22 - k12 * r2) - r0 * (k10 * k22 - k12 * k20) + k02 * (k10 * r2 - r1 * k20)) / det
    e2 = (k00 * (k11 * r2 - r1 * k21) - k01 * (k10 * r2 - r1 * k20) + r0 * (k10 * k21 - k11 * k20)) / det
    return e0, e1, e2


@njit(cache=True)
def dynamic_pressure_area(V, h, p):
    """qbar S, lbf/ft (shared by every term of the control-oriented model at one instant)."""
    return dynamic_pressure(V, h, p) * p[I_S]


@njit(cache=True)
def control_gains(V, h, alpha_hat, p):
    """Input gains of (12), (14), (16): (g_V(alpha_hat), g_gamma, g_q); g_alpha = 1.

    g_V = (qbar S/m) CT_phi(alpha_hat), g_gamma = qbar S CL_a/(m V),
    g_q = (qbar S cbar/Iyy)(CM_de + k_ec CM_dc).
    """
    return control_gains_at(dynamic_pressure_area(V, h, p), V, alpha_hat, p)


@njit(cache=True)
def control_gains_at(qS, V, alpha_hat, p):
    """:func:`control_gains` for a given qbar S."""
    ct_phi, _ = thrust_coefficients(alpha_hat, p)
    g_V = qS / p[I_M] * ct_phi
    g_gamma = qS * p[I_CL_A] / (p[I_M] * V)
    g_q = qS * p[I_CBAR] / p[I_IYY] * (p[I_CM_DE] + p[I_K_EC] * p[I_CM_DC])
    return g_V, g_gamma, g_q


@njit(cache=True)
def control_oriented_model(V, h, alpha_hat, gamma_hat, phi, delta_e, quasi_static, p):
    """Known parts of the control-oriented model (12)-(16), docs/controller.md.

    f_V = (qbar S/m)(CT(alpha) - CD(alpha, delta_e, delta_c)) - g gamma,
    f_gamma = (qbar S/(m V))(CL_de delta_e + CL_dc delta_c + CL_0) - g/V, f_alpha = -f_gamma,
    f_q = (qbar S/Iyy)(zT (CT_phi(alpha) phi + CT(alpha)) + cbar (CM_a2 alpha^2 + CM_a alpha + CM_0)),
    with delta_c = k_ec delta_e. With ``quasi_static`` the nominal eta-terms at the quasi-static
    deflection (:func:`quasi_static_eta`) are added to f_V, f_gamma and f_q.

    Returns
    -------
    (f_V, f_gamma, f_q, eta1_qs, eta2_qs, eta3_qs)
    """
    return control_oriented_model_at(dynamic_pressure_area(V, h, p), V, alpha_hat, gamma_hat, phi,
                                     delta_e, quasi_static, p)


@njit(cache=True)
def control_oriented_model_at(qS, V, alpha_hat, gamma_hat, phi, delta_e, quasi_static, p):
    """:func:`control_oriented_model` for a given qbar S (computed once per controller update)."""
    terms = model_coefficients(qS, alpha_hat, delta_e, quasi_static, p)
    f_V, f_gamma, f_q = model_from_coefficients(qS, V, gamma_hat, phi, terms, p)
    return f_V, f_gamma, f_q, terms[5], terms[6], terms[7]


@njit(cache=True)
def model_coefficients(qS, alpha_hat, delta_e, quasi_static, p):
    """The coefficient sums of (12)-(16) that do not depend on phi: (CT_phi, CT (+ eta terms),
    CD, CL (without CL_a alpha), CM (without the control terms), eta1_qs, eta2_qs, eta3_qs).

    The joint solution of (40) and (42) reuses them between passes that change only phi.
    """
    delta_c = p[I_K_EC] * delta_e
    a = alpha_hat
    ct_phi, ct = thrust_coefficients(a, p)
    cd = (p[I_CD_A2] * a * a + p[I_CD_A] * a + p[I_CD_DE2] * delta_e * delta_e
          + p[I_CD_DE] * delta_e + p[I_CD_DC2] * delta_c * delta_c + p[I_CD_DC] * delta_c + p[I_CD_0])
    cl = p[I_CL_DE] * delta_e + p[I_CL_DC] * delta_c + p[I_CL_0]
    cm = p[I_CM_A2] * a * a + p[I_CM_A] * a + p[I_CM_0]
    ct_total = ct
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    if quasi_static:
        e0, e1, e2 = quasi_static_eta(qS, a, delta_e, delta_c, p)
        ct_total += p[I_CT_ETA] * e0 + p[I_CT_ETA + 1] * e1 + p[I_CT_ETA + 2] * e2
        cd += p[I_CD_ETA] * e0 + p[I_CD_ETA + 1] * e1 + p[I_CD_ETA + 2] * e2
        cl += p[I_CL_ETA] * e0 + p[I_CL_ETA + 1] * e1 + p[I_CL_ETA + 2] * e2
        cm += p[I_CM_ETA] * e0 + p[I_CM_ETA + 1] * e1 + p[I_CM_ETA + 2] * e2
    return ct_phi, ct_total, cd, cl, cm, e0, e1, e2


@njit(cache=True)
def model_from_coefficients(qS, V, gamma_hat, phi, terms, p):
    """(f_V, f_gamma, f_q) of (12), (14), (16) from :func:`model_coefficients`."""
    ct_phi, ct_total, cd, cl, cm = terms[0], terms[1], terms[2], terms[3], terms[4]
    m = p[I_M]
    g = p[I_G]
    f_V = qS / m * (ct_total - cd) - g * gamma_hat                                   # (12)
    f_gamma = qS / (m * V) * cl - g / V                                              # (14)
    f_q = qS / p[I_IYY] * (p[I_ZT] * (ct_phi * phi + ct_total) + p[I_CBAR] * cm)     # (16)
    return f_V, f_gamma, f_q
