"""Small compiled kernels of the ``robust`` controller (ours, not the paper's; docs/robust.md).

Each kernel is one equation group: the notch on the pitch rate, the altitude observer and its
gain placement, the limited command filter with its Farrell-Polycarpou compensation, the
reference governor, and the adaptive law with normalized regressor, dead-zone and projection.
Equation labels (R1)-(R9) are the ones of docs/robust.md; the paper's equations they replace or
extend are named in each docstring.
"""

from __future__ import annotations

import math

from numba import njit

from fahv.control.model import quasi_static_eta
from fahv.vehicle.forces import thrust_coefficients
from fahv.vehicle.parameters import I_CL_A, I_CL_ETA, I_G, I_K_EC, I_M

__all__ = ["engagement_boost", "innovation_consistency", "notch_output", "notch_derivatives",
           "lift_slope", "thrust_lift", "packed_index", "unpack_covariance", "riccati_derivative",
           "altitude_observer", "limited_command_filter", "compensation_derivative",
           "governor_axis", "dead_zone", "projected_law", "altitude_gain_factor",
           "pitch_rate_predictor", "velocity_observer", "alpha_filter_omega", "predictor_gains",
           "learning_fraction", "trim_alpha_bounds", "fuel_bounds", "riccati_vertical_velocity",
           "vertical_velocity_injection"]


@njit(cache=True, error_model="numpy")
def lift_slope(qS, V, alpha_hat, delta_e, quasi_static, p):
    """Total angle-of-attack effectiveness of the modelled lift, equation (R9).

    G = qbar S (CL_a + CL_eta . d eta_qs/d alpha)/(m V): the paper's g_gamma plus the lift of the
    quasi-static bending, which grows with alpha (about half of CL_a on the shipped data). The
    laws divide by this G, so the part of f_gamma that moves with alpha_hat is not fed back as a
    hidden extra gain. The derivative of eta_qs is a central difference (exact: eta_qs is at most
    quadratic in alpha).
    """
    G = qS * p[I_CL_A] / (p[I_M] * V)
    if not quasi_static:
        return G
    da = 1e-3
    dc = p[I_K_EC] * delta_e
    a0, a1, a2 = quasi_static_eta(qS, alpha_hat + da, delta_e, dc, p)
    b0, b1, b2 = quasi_static_eta(qS, alpha_hat - da, delta_e, dc, p)
    dcl = (p[I_CL_ETA] * (a0 - b0) + p[I_CL_ETA + 1] * (a1 - b1)
           + p[I_CL_ETA + 2] * (a2 - b2)) / (2.0 * da)
    return G + qS * dcl / (p[I_M] * V)


@njit(cache=True, error_model="numpy")
def thrust_lift(qS, V, alpha_hat, gamma_hat, phi, p):
    """Terms of (3) that the control-oriented model (14) drops, equation (R9).

    T sin(alpha)/(m V) (Assumption 2 of the paper: about 7 % of the lift at full thrust) and the
    gravity term g (1 - cos gamma)/V, with the nominal thrust (7) at alpha_hat and phi (rigid
    part), and the slope T cos(alpha)/(m V) of the first.

    Returns
    -------
    (term, slope)
        rad/s and 1/s.
    """
    ct_phi, ct = thrust_coefficients(alpha_hat, p)
    t_m = qS * (ct_phi * phi + ct) / p[I_M]
    term = t_m * math.sin(alpha_hat) / V + p[I_G] * (1.0 - math.cos(gamma_hat)) / V
    return term, t_m * math.cos(alpha_hat) / V


@njit(cache=True, error_model="numpy")
def notch_output(xdot, u, omega, zeta_num, zeta_den):
    """Notch output y = u + 2 (zeta_num - zeta_den) omega x', equation (R1).

    With x'' + 2 zeta_den omega x' + omega^2 x = u this is
    N(s) = (s^2 + 2 zeta_num omega s + omega^2)/(s^2 + 2 zeta_den omega s + omega^2) applied to u:
    unit gain at DC, gain zeta_num/zeta_den at omega.
    """
    return u + 2.0 * (zeta_num - zeta_den) * omega * xdot


@njit(cache=True, error_model="numpy")
def notch_derivatives(x, xdot, u, omega, zeta_den):
    """(x', x'') of the notch state, x'' = u - 2 zeta_den omega x' - omega^2 x, equation (R1)."""
    return xdot, u - 2.0 * zeta_den * omega * xdot - omega * omega * x


@njit(cache=True, error_model="numpy")
def limited_command_filter(x, xdot, u, omega, zeta, lo, hi, rate_max):
    """Second-order command filter with magnitude and rate limits, equation (R4).

    x'' = 2 zeta omega (S_R(omega/(2 zeta) (S_M(u) - x)) - x'), S_M the clip to [lo, hi] and S_R
    the clip to [-rate_max, rate_max] (the filter of Farrell, Polycarpou, Sharma and Dong,
    command-filtered backstepping). Without active limits it is the paper's linear command
    filter omega^2 (u - x) - 2 zeta omega x'.
    """
    um = min(max(u, lo), hi)
    v = omega / (2.0 * zeta) * (um - x)
    v = min(max(v, -rate_max), rate_max)
    return xdot, 2.0 * zeta * omega * (v - xdot)


@njit(cache=True, error_model="numpy", inline="always")
def learning_fraction(P_dd, sd_ref):
    """min(1, P_dd/sd_ref^2): 1 while the observer still learns the lift, 0 once it is learnt.

    The schedule fraction of (R4a) and (R12a); a round-off negative variance counts as 0.
    """
    return min(1.0, max(P_dd, 0.0) / (sd_ref * sd_ref))


@njit(cache=True, error_model="numpy")
def alpha_filter_omega(P_dd, omega_fast, omega_settled, sd_ref):
    """Bandwidth of the alpha_d command filter scheduled on the lift residual's variance (R4a).

    omega_settled + (omega_fast - omega_settled) min(1, P_dd/sd_ref^2): fast while the observer
    still learns the lift (the transient of an off-trim start), slower once its 1-sigma is below
    ``sd_ref``, where the altitude noise that alphadot_c carries to the elevator dominates.

    Parameters
    ----------
    P_dd : float
        The observer's variance of the lift residual (R3), (rad/s)^2.
    omega_fast, omega_settled : float
        Filter bandwidths at engagement and once learnt, rad/s.
    sd_ref : float
        1-sigma of the lift residual where the schedule starts to slow the filter, rad/s.

    Returns
    -------
    float
        The bandwidth, rad/s, between ``omega_settled`` and ``omega_fast``.
    """
    return omega_settled + (omega_fast - omega_settled) * learning_fraction(P_dd, sd_ref)


@njit(cache=True, error_model="numpy")
def predictor_gains(P_dd, sd_ref, l, beta, factor, boost=1.0):
    """Injection and learning gain of a predictor at engagement, equation (R12a).

    Used for the pitch-rate predictor (R12) and the velocity predictor (R13). With
    f = :func:`learning_fraction` the schedule fraction of (R4a), the predictor's bandwidth is
    scaled by k = 1 + (factor - 1) f: k l and k^2 beta, so the pair keeps its damping
    (critically damped for beta = l^2/4) and the residual -- for the pitch rate the truth's trim
    moment at an off-trim start -- is found ``factor`` times faster while the observer still
    learns the lift; once the lift is learnt the predictor is back at (l, beta).

    Parameters
    ----------
    P_dd : float
        The observer's variance of the lift residual (R3), (rad/s)^2.
    sd_ref : float
        1-sigma of the lift residual where the schedule starts to settle, rad/s.
    l, beta : float
        Settled injection (1/s) and learning gain of (R12) or (R13), (R8).
    factor : float
        Bandwidth factor at engagement (>= 1).
    boost : float, optional
        A further bandwidth factor, the boost of :func:`engagement_boost` (R12b); 1 for none.

    Returns
    -------
    (l, beta)
        The scheduled injection and learning gain.
    """
    k = 1.0 + (factor - 1.0) * learning_fraction(P_dd, sd_ref)
    return k * l * boost, k * k * beta * (boost * boost)


#: Order of the observer's states in the covariance: y = h/V, gamma, theta = alpha + gamma,
#: the lift residual d, the lift-slope error g and the gyro bias b (rad, rad/s or 1/s).
KF_Y, KF_GAMMA, KF_THETA, KF_D, KF_G, KF_B = 0, 1, 2, 3, 4, 5
N_KF = 6
#: Packed upper triangle of the symmetric 6 x 6 covariance (row-major), 21 numbers.
N_KF_PACKED = 21


@njit(cache=True, inline="always", error_model="numpy")
def packed_index(i, j):
    """Index of P[i, j] in the packed upper triangle of the observer covariance."""
    if i > j:
        i, j = j, i
    return i * N_KF - (i * (i - 1)) // 2 + (j - i)


@njit(cache=True, error_model="numpy")
def unpack_covariance(packed, P):
    """The symmetric 6 x 6 covariance ``P`` from its packed upper triangle."""
    for i in range(N_KF):
        for j in range(N_KF):
            P[i, j] = packed[packed_index(i, j)]


@njit(cache=True, error_model="numpy")
def riccati_derivative(P, g_total, scale, alpha_rel, q, r_y, AP, dpacked):
    """Covariance derivative of the altitude observer (Kalman-Bucy filter), equation (R3).

    P' = A P + P A^T + Q - P C^T C P / r_y for the linearised model::

        y' = gamma                                   (y = h/V, the measurement, noise r_y rad^2 s)
        gamma' = G (theta - gamma) + s (d + g (alpha - alpha_0)) + ...
        theta' = q_gyro - b,  d' = w_d,  g' = w_g,  b' = w_b

    with G = ``g_total`` (nominal lift slope plus the estimated error s g), s = ``scale``
    (qbar S/(m V) over its value at engagement: d and g are coefficient errors), ``alpha_rel`` =
    alpha_hat - alpha_0 the regressor of the lift-slope error, and ``q`` the diagonal of Q
    (intensities of the gyro noise on theta and of the random walks of d, g, b). ``AP`` is
    caller-owned 6 x 6 scratch; the packed upper triangle of P' is written into ``dpacked``.
    """
    G = g_total
    for j in range(N_KF):
        AP[KF_Y, j] = P[KF_GAMMA, j]
        AP[KF_GAMMA, j] = (G * (P[KF_THETA, j] - P[KF_GAMMA, j])
                           + scale * (P[KF_D, j] + alpha_rel * P[KF_G, j]))
        AP[KF_THETA, j] = -P[KF_B, j]
        AP[KF_D, j] = 0.0
        AP[KF_G, j] = 0.0
        AP[KF_B, j] = 0.0
    for i in range(N_KF):
        for j in range(i, N_KF):
            v = AP[i, j] + AP[j, i] - P[i, KF_Y] * P[j, KF_Y] / r_y
            if i == j:
                v += q[i]
            dpacked[packed_index(i, j)] = v


@njit(cache=True, error_model="numpy")
def altitude_observer(h_m, h_hat, gamma_hat, alpha_hat, b_hat, V, q_f, gamma_rate, P, r_y):
    """Observer driven by the altitude innovation, equation (R2); replaces (27)-(28).

    With the innovation e = (h - h_hat)/V (rad), the gains L = P[:, y]/r_y of
    :func:`riccati_derivative` and the modelled flight-path rate
    ``gamma_rate`` = F_hat_gamma + G alpha_hat (lift residual and lift-slope error included)::

        h_hat'     = V sin(gamma_hat) + V L_y e
        gamma_hat' = gamma_rate + L_gamma e                                        (27) + injection
        alpha_hat' = (q_f - b_hat) - gamma_rate + (L_theta - L_gamma) e             (28) + injection
        b_hat'     = L_b e

    F_hat_alpha = -F_hat_gamma (alphadot = q - gammadot), so the pitch attitude
    alpha_hat + gamma_hat integrates the bias-corrected gyro, corrected by L_theta e only. The lift
    residual is learned with the gain L_d (:func:`projected_law`), the lift-slope error with L_g.

    Returns
    -------
    (h_hat', gamma_hat', alpha_hat', b_hat', e, L_d, L_g)
    """
    e = (h_m - h_hat) / V
    Ly = P[KF_Y, KF_Y] / r_y
    Lg = P[KF_GAMMA, KF_Y] / r_y
    Lt = P[KF_THETA, KF_Y] / r_y
    dh = V * math.sin(gamma_hat) + V * Ly * e
    dg = gamma_rate + Lg * e
    da = (q_f - b_hat) - gamma_rate + (Lt - Lg) * e
    db = P[KF_B, KF_Y] / r_y * e
    return dh, dg, da, db, e, P[KF_D, KF_Y] / r_y, P[KF_G, KF_Y] / r_y


@njit(cache=True, error_model="numpy")
def riccati_vertical_velocity(P, w_z, dpacked):
    """The covariance term of an inertial vertical-velocity measurement, equation (R3b).

    With z = hdot_m/V = sin(gamma) (the measurement row C_z = e_gamma, noise intensity r_z rad^2
    s) the Kalman-Bucy filter's covariance derivative gains -P C_z^T C_z P/r_z: subtracts
    P[i, gamma] P[j, gamma] ``w_z`` (w_z = 1/r_z) from the packed derivative ``dpacked`` of
    :func:`riccati_derivative`.
    """
    for i in range(N_KF):
        for j in range(i, N_KF):
            dpacked[packed_index(i, j)] -= P[i, KF_GAMMA] * P[j, KF_GAMMA] * w_z


@njit(cache=True, error_model="numpy")
def vertical_velocity_injection(hdot_m, gamma_hat, V, P, w_z):
    """Output injection of an inertial vertical velocity into the observer, equation (R2b).

    With the innovation e_z = hdot_m/V - sin(gamma_hat) and the gains L_z = P[:, gamma] w_z of
    :func:`riccati_vertical_velocity`, the terms added to (R2)::

        h_hat' += V L_z,y e_z,   gamma_hat' += L_z,gamma e_z,
        alpha_hat' += (L_z,theta - L_z,gamma) e_z,   b_hat' += L_z,b e_z

    and to the lift residual's and the lift-slope error's learning L_z,d e_z, L_z,g e_z.

    Returns
    -------
    (dh, dgamma, dalpha, db, dd, dg)
    """
    e = hdot_m / V - math.sin(gamma_hat)
    k = w_z * e
    return (V * P[KF_Y, KF_GAMMA] * k, P[KF_GAMMA, KF_GAMMA] * k,
            (P[KF_THETA, KF_GAMMA] - P[KF_GAMMA, KF_GAMMA]) * k, P[KF_B, KF_GAMMA] * k,
            P[KF_D, KF_GAMMA] * k, P[KF_G, KF_GAMMA] * k)


@njit(cache=True, error_model="numpy")
def innovation_consistency(m, innovation, var_h, r_h, tau, chi2, excess_max):
    """Consistency test of the altitude innovation, equation (R3a).

    m' = (innovation - m)/tau is the innovation h - h_hat (ft) averaged over ``tau``; under the
    observer's own model its variance is var_h + r_h/(2 tau), with ``var_h`` = V^2 P_yy the
    variance of h_hat and ``r_h`` the altitude noise intensity (ft^2 s). The excess
    min(max(m^2/(var chi2) - 1, 0), excess_max) is 0 while the innovation is as small as the model
    says (``chi2`` the squared threshold in sigmas) and grows when a model error the observer does
    not know makes h_hat drift: the caller adds it, times the inflation intensity, to the lift
    residual's random walk, so the covariance opens and the filter follows the truth again.

    Returns
    -------
    (m', excess)
    """
    var = var_h + r_h / (2.0 * tau)
    excess = min(max(m * m / (var * chi2) - 1.0, 0.0), excess_max)
    return (innovation - m) / tau, excess


@njit(cache=True, error_model="numpy")
def pitch_rate_predictor(q_hat, de_m, e, F_hat_q, g_q, de_cmd, l_q, w_de, rate_max):
    """Pitch-rate predictor of the moment residual's adaptation, equation (R12).

    q_hat' = F_hat_q + g_q de_m + l_q e (the model (16) with the injection of the prediction error
    e = q - q_hat) and de_m' = clip(w_de (de_cmd - de_m), -rate_max, rate_max), a first-order
    model of the elevator servo and the computation delay with the surface's rate limit. The
    moment residual is learned from e: it measures the model's error, not the pitch loop's lag
    behind a fast command, so a manoeuvre does not wind the weights up; with the rate limit in the
    model a large command step is not learnt as a moment error while the surface slews.

    Returns
    -------
    (q_hat', de_m')
    """
    return F_hat_q + g_q * de_m + l_q * e, min(max(w_de * (de_cmd - de_m), -rate_max), rate_max)


@njit(cache=True, error_model="numpy")
def engagement_boost(t, factor, duration):
    """Bandwidth factor of the pitch-rate predictor just after engagement, equation (R12b).

    k = 1 + (factor - 1) max(0, 1 - t/duration): ``factor`` at t = 0, fading linearly to 1 at
    t = ``duration``. It is the ``boost`` of :func:`predictor_gains`, which multiplies the
    injection by k and the learning gain by k^2 (the pair stays critically damped). Before the elevator has moved far from the engagement trim the
    servo and the delay hardly matter and the moment residual of an off-trim start is found from
    the first gyro samples; by ``duration`` the elevator is moving and the (R12a) gains apply.
    """
    return 1.0 + (factor - 1.0) * max(0.0, 1.0 - t / duration)


@njit(cache=True, error_model="numpy")
def trim_alpha_bounds(alpha_hat, F_hat_q, M_alpha, g_q, de_min, de_max, margin, lo, hi,
                      slope_min):
    """Angle-of-attack range the elevator can trim, equation (R4b).

    The modelled moment F_hat_q + g_q delta_e is balanced at the trim elevator
    delta_t = -F_hat_q/g_q, which moves with alpha at k_t = -M_alpha/g_q (4-5 deg per deg: the
    short period is unstable). alpha_c is kept where delta_t stays ``margin`` inside the elevator's
    limits: [alpha_hat + (de_min + margin - delta_t)/k_t, alpha_hat + (de_max - margin -
    delta_t)/k_t], within the fixed protection limits [lo, hi]. Beyond it the elevator
    saturates on the trim and the unstable short period runs away. Where k_t < ``slope_min`` (a
    stable or neutral pitch) the trim does not run away and [lo, hi] is returned.
    """
    k_t = -M_alpha / g_q
    if k_t < slope_min:
        return lo, hi
    delta_t = -F_hat_q / g_q
    a_lo = max(lo, alpha_hat + (de_min + margin - delta_t) / k_t)
    a_hi = min(hi, alpha_hat + (de_max - margin - delta_t) / k_t)
    if a_lo > a_hi:                     # outside [lo, hi]: the fixed limit nearer to the trim
        a_lo = a_hi = min(max(0.5 * (a_lo + a_hi), lo), hi)
    return a_lo, a_hi


@njit(cache=True, error_model="numpy")
def fuel_bounds(phi_m, de_0, M_phi, g_q, de_min, de_max, margin, lo, hi, slope_min):
    """Fuel-ratio range that leaves the elevator its demand, equation (R4c).

    The thrust line's moment M_phi (phi - phi_m) moves the elevator the law (40) asks for,
    ``de_0`` at the servo model's fuel ratio phi_m, at k_p = -M_phi/g_q (about 3 deg of elevator
    per unit phi, nose-up thrust). phi is kept where that demand stays ``margin`` inside the
    elevator's limits: [phi_m + (de_min + margin - de_0)/k_p, phi_m + (de_max - margin -
    de_0)/k_p] within the fuel limits [lo, hi] (the range of :func:`trim_alpha_bounds` with phi
    for alpha and the demand for the trim). When the law asks for more nose-down elevator than
    the surface has, the thrust that pitches the vehicle up is cut. Where k_p < ``slope_min``
    the thrust does not pitch the vehicle and [lo, hi] is returned.
    """
    return trim_alpha_bounds(phi_m, -g_q * de_0, M_phi, g_q, de_min, de_max, margin, lo, hi,
                             slope_min)


@njit(cache=True, error_model="numpy")
def velocity_observer(V_m, V_hat, phi_m, F_hat_V, g_V, phi_cmd, l_V, tau_phi):
    """Velocity predictor, equation (R13).

    V_hat' = F_hat_V + g_V phi_m + l_V (V - V_hat), with phi_m' = (phi_cmd - phi_m)/tau_phi the
    fuel flow as one lag: the model (12) with output injection. The velocity law (42) acts on
    V_hat, so the sensor's noise reaches the fuel command attenuated instead of multiplied by
    k_V/g_V; the velocity residual learns from the prediction error V - V_hat.

    Returns
    -------
    (V_hat', phi_m')
    """
    return F_hat_V + g_V * phi_m + l_V * (V_m - V_hat), (phi_cmd - phi_m) / tau_phi


@njit(cache=True, error_model="numpy")
def altitude_gain_factor(e_h, e_0, factor_max, e_large, factor_large):
    """Error-dependent factor of the altitude gain, equation (R10).

    f = 1 + (e_h/e_0)^2, at most ``factor_max``: altitude errors of the size of the measurement
    noise see the base gain k_h, a start's transient of a few feet a stiffer correction. Beyond
    ``e_large`` (> 0; 0 turns it off) the correction f e_h stops growing until the factor has
    fallen to ``factor_large``: f = min(f, max(f(e_large) e_large/|e_h|, factor_large)). A large
    error is one the rate-limited alpha command cannot follow at once, and a stiff outer loop
    there sustains a growing relay oscillation; the factor never exceeds the first form's.
    """
    r = e_h / e_0
    f = min(1.0 + r * r, factor_max)
    a = abs(e_h)
    if e_large > 0.0 and a > e_large:
        r_l = e_large / e_0
        f_l = min(1.0 + r_l * r_l, factor_max)
        f = min(f, max(f_l * e_large / a, factor_large))
    return f


@njit(cache=True, error_model="numpy")
def compensation_derivative(k, xi, g, x_c, x_c0, xi_next):
    """Compensating signal of command-filtered backstepping, equation (R5).

    xi' = -k xi + g (x_c - x_c0) + g xi_next: x_c the filtered (limited) command, x_c0 the
    unfiltered virtual control, g the input gain of the step and xi_next the next step's signal
    (0 at the last step, where x_c is the limited actuator command and x_c0 the computed one).
    The compensated error e - xi drives the laws and the adaptation, so limits and filter lag do
    not wind them up.
    """
    return -k * xi + g * (x_c - x_c0) + g * xi_next


@njit(cache=True, error_model="numpy")
def governor_axis(x, v, x_r, v_r, a_r, omega, zeta, a_lo, a_hi, v_lo, v_hi, tau, catch_max,
                  braking=True):
    """One axis of the reference governor, equation (R6).

    a = a_r + S_C(2 zeta omega (v_r - v + v*)) with v* = omega (x_r - x)/(2 zeta) clipped to
    +-sqrt(catch_max abs(x_r - x)): the reference's acceleration plus a catch-up term clipped to
    [-catch_max, catch_max], then bounded so that the rate v approaches its bounds [v_lo, v_hi]
    with time constant ``tau`` at most, then clipped to [a_lo, a_hi]. For errors below
    4 zeta^2 catch_max/omega^2 the catch-up is the PD omega^2 (x_r - x) + 2 zeta omega (v_r - v);
    beyond, the closing rate follows the braking curve of a deceleration catch_max/2 (R6b), so a
    long catch-up stops at the reference instead of overshooting it (``braking`` False: the PD
    throughout, the governor before (R6b)). When no bound is active and
    (x, v) start on the reference, x follows x_r exactly; a governed reference catches up gently
    instead of switching between the acceleration bounds.

    Returns
    -------
    (x', v', a, active)
        ``active`` is 1.0 while a bound changes the acceleration.
    """
    e = x_r - x
    c = omega * omega * e + 2.0 * zeta * omega * (v_r - v)
    if braking:
        # half the catch-up acceleration brakes: the velocity loop keeps the rest to follow it
        v_brake = math.sqrt(catch_max * abs(e))
        if omega * abs(e) > 2.0 * zeta * v_brake:
            c = 2.0 * zeta * omega * (v_r - v + math.copysign(v_brake, e))
    a0 = a_r + c
    a = a_r + min(max(c, -catch_max), catch_max)
    a = min(a, (v_hi - v) / tau)
    a = max(a, (v_lo - v) / tau)
    a = min(max(a, a_lo), a_hi)
    return v, a, a, 1.0 if a != a0 else 0.0


@njit(cache=True, error_model="numpy")
def dead_zone(e, width):
    """e - width sign(e) outside [-width, width], 0 inside, equation (R7) (continuous)."""
    if e > width:
        return e - width
    if e < -width:
        return e + width
    return 0.0


@njit(cache=True, error_model="numpy")
def projected_law(theta, phi, e, beta, sigma, bound, extra, dtheta):
    """Adaptive law with normalized regressor and projection onto a box, equation (R8).

    theta_i' = beta e phi_i/n - sigma theta_i with n = phi^T phi + ``extra`` (the squared norm of
    further regressors adapted with the same error), set to 0 where theta_i is on the bound
    |theta_i| = ``bound`` and the rate points outward; replaces (37), (41), (43). With
    ``extra`` = 0, theta'^T phi = beta e - sigma theta^T phi. Written into ``dtheta``.

    Returns
    -------
    float
        The normalization n.
    """
    n = extra
    for i in range(phi.shape[0]):
        n += phi[i] * phi[i]
    scale = beta * e / n if n > 0.0 else 0.0
    for i in range(theta.shape[0]):
        r = scale * phi[i] - sigma * theta[i]
        if (theta[i] >= bound and r > 0.0) or (theta[i] <= -bound and r < 0.0):
            r = 0.0
        dtheta[i] = r
    return n
