"""Each kernel of the robust controller (docs/robust.md, (R1)-(R13)) against a hand-evaluated case."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from fahv.control import robust_kernels as rk
from fahv.control.model import dynamic_pressure_area, quasi_static_eta
from fahv.vehicle.forces import thrust_coefficients
from fahv.vehicle.parameters import default_parameters


def test_notch_R1_unit_dc_gain_and_depth():
    w, zn, zd = 21.35, 0.02, 0.04
    # DC: at rest x = u/w^2, x' = 0 -> y = u and no motion
    u = 0.01
    dx, ddx = rk.notch_derivatives(u / w ** 2, 0.0, u, w, zd)
    assert (dx, ddx) == (0.0, pytest.approx(0.0, abs=1e-18))
    assert rk.notch_output(0.0, u, w, zn, zd) == u
    # y = u + 2 (zn - zd) w x': by hand with x' = 0.5
    assert rk.notch_output(0.5, 1.0, w, zn, zd) == pytest.approx(1.0 + 2 * (-0.02) * w * 0.5)
    # frequency response of the state-space form equals N(jw) = (s^2+2 zn w s+w^2)/(s^2+2 zd w s+w^2)
    for om in (5.0, w, 40.0):
        s = 1j * om
        X = 1.0 / (s * s + 2 * zd * w * s + w * w)       # x per unit u
        Y = 1.0 + 2 * (zn - zd) * w * s * X
        N = (s * s + 2 * zn * w * s + w * w) / (s * s + 2 * zd * w * s + w * w)
        assert Y == pytest.approx(N, rel=1e-12)
    assert abs((1.0 + 2 * (zn - zd) * w * 1j * w / (2 * zd * w * 1j * w))) == pytest.approx(zn / zd)


def test_lift_slope_R9_by_hand():
    par = default_parameters()
    p = par.to_array()
    V, h, a, de = 7846.4, 85000.0, 0.0219, 0.14
    qS = dynamic_pressure_area(V, h, p)
    G_rigid = qS * par["CL_a"] / (par["m"] * V)
    assert rk.lift_slope(qS, V, a, de, False, p) == pytest.approx(G_rigid, rel=1e-14)
    # with N_a2 = 0 and N_eta = 0, eta_qs is linear in alpha: d eta_i/d alpha = qS N_a_i / w_i^2
    deta = qS * np.asarray(par["N_a"]) / np.asarray(par["omega"]) ** 2
    G = G_rigid + qS * float(np.dot(par["CL_eta"], deta)) / (par["m"] * V)
    assert rk.lift_slope(qS, V, a, de, True, p) == pytest.approx(G, rel=1e-9)
    e1 = quasi_static_eta(qS, a + 1e-3, de, -de, p)
    e0 = quasi_static_eta(qS, a, de, -de, p)
    assert (e1[0] - e0[0]) / 1e-3 == pytest.approx(deta[0], rel=1e-9)


def test_thrust_lift_R9_by_hand():
    p = default_parameters().to_array()
    V, h, a, gam, phi = 8000.0, 90000.0, 0.03, 0.02, 0.5
    qS = dynamic_pressure_area(V, h, p)
    ct_phi, ct = thrust_coefficients(a, p)
    m = default_parameters()["m"]
    T_m = qS * (ct_phi * phi + ct) / m
    term, slope = rk.thrust_lift(qS, V, a, gam, phi, p)
    assert term == pytest.approx(T_m * math.sin(a) / V + 32.17 * (1 - math.cos(gam)) / V, rel=1e-13)
    assert slope == pytest.approx(T_m * math.cos(a) / V, rel=1e-13)


def test_packed_covariance_round_trip():
    A = np.arange(36.0).reshape(6, 6)
    S = A + A.T
    packed = np.array([S[i, j] for i in range(6) for j in range(i, 6)])
    assert packed.size == rk.N_KF_PACKED
    P = np.zeros((6, 6))
    rk.unpack_covariance(packed, P)
    np.testing.assert_array_equal(P, S)
    assert rk.packed_index(2, 4) == rk.packed_index(4, 2) == 6 + 5 + 2


def _riccati_matrices(G, s, ar):
    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, 1], A[1, 2], A[1, 3], A[1, 4] = -G, G, s, s * ar
    A[2, 5] = -1.0
    C = np.zeros((1, 6))
    C[0, 0] = 1.0
    return A, C


def test_riccati_R3_matches_the_matrix_form():
    rng = np.random.default_rng(3)
    M = rng.normal(size=(6, 6))
    P = M @ M.T * 1e-6
    G, s, ar, r = 0.2, 1.1, 0.004, 1.6e-10
    q = np.array([0.0, 0.0, 3e-10, 2.5e-11, 4e-8, 3e-14])
    dpacked = np.zeros(21)
    rk.riccati_derivative(P, G, s, ar, q, r, np.zeros((6, 6)), dpacked)
    A, C = _riccati_matrices(G, s, ar)
    ref = A @ P + P @ A.T + np.diag(q) - P @ C.T @ C @ P / r
    got = np.zeros((6, 6))
    rk.unpack_covariance(dpacked, got)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_riccati_steady_state_is_the_algebraic_solution():
    """At the steady-state covariance of a reduced, observable model the derivative vanishes."""
    G, r = 0.2, 1.6e-10
    A = np.array([[0.0, 1.0, 0.0], [0.0, -G, 1.0], [0.0, 0.0, 0.0]])   # y, gamma, d
    C = np.array([[1.0, 0.0, 0.0]])
    Q = np.diag([0.0, 0.0, 2.5e-11])
    P3 = solve_continuous_are(A.T, C.T, Q, np.array([[r]]))
    assert np.abs(_reduced_riccati_derivative(P3, G, r)).max() < 1e-9 * np.abs(P3).max()


def _reduced_riccati_derivative(P3, G, r, r_z=None):
    """(R3) (and (R3b) with ``r_z``) at the covariance ``P3`` of the reduced model [y, gamma, d],
    embedded in the kernel's six states (theta, g, b uncoupled): the 6 x 6 derivative."""
    P = np.zeros((6, 6))
    idx = [0, 1, 3]                  # y, gamma, d in the kernel's order
    for i, a in enumerate(idx):
        for j, b in enumerate(idx):
            P[a, b] = P3[i, j]
    dpacked = np.zeros(21)
    # theta and g absent: G (theta - gamma) with P_theta = 0 contributes -G P_gamma only
    rk.riccati_derivative(P, G, 1.0, 0.0, np.array([0, 0, 0, 2.5e-11, 0, 0.0]), r,
                          np.zeros((6, 6)), dpacked)
    if r_z is not None:
        rk.riccati_vertical_velocity(P, 1.0 / r_z, dpacked)
    out = np.zeros((6, 6))
    rk.unpack_covariance(dpacked, out)
    return out


def test_altitude_observer_R2_by_hand():
    P = np.zeros((6, 6))
    P[:, 0] = P[0, :] = [2e-10, 1e-10, 3e-10, 4e-12, 5e-9, -1e-13]
    r = 1.6e-10
    h, hh, gh, ah, bh, V, qf, rate = 85010.0, 85000.0, 0.001, 0.02, 1e-5, 8000.0, 0.002, 3e-4
    dh, dg, da, db, e, Ld, Lg = rk.altitude_observer(h, hh, gh, ah, bh, V, qf, rate, P, r)
    e_ref = 10.0 / 8000.0
    assert e == pytest.approx(e_ref)
    assert dh == pytest.approx(V * math.sin(gh) + V * (2e-10 / r) * e_ref)
    assert dg == pytest.approx(rate + (1e-10 / r) * e_ref)
    assert da == pytest.approx((qf - bh) - rate + (3e-10 - 1e-10) / r * e_ref)
    assert db == pytest.approx(-1e-13 / r * e_ref)
    assert (Ld, Lg) == (pytest.approx(4e-12 / r), pytest.approx(5e-9 / r))
    # the pitch attitude alpha_hat + gamma_hat integrates the bias-corrected gyro plus L_theta e
    assert dg + da == pytest.approx(qf - bh + 3e-10 / r * e_ref)


def test_riccati_R3b_adds_the_vertical_velocity_row():
    """(R3) + (R3b) is the matrix Riccati equation with both measurement rows, y and gamma."""
    rng = np.random.default_rng(5)
    M = rng.normal(size=(6, 6))
    P = M @ M.T * 1e-6
    G, s, ar, r, r_z = 0.2, 1.1, 0.004, 1.6e-10, 1.5e-11
    q = np.array([0.0, 0.0, 3e-10, 2.5e-11, 4e-8, 3e-14])
    dpacked = np.zeros(21)
    rk.riccati_derivative(P, G, s, ar, q, r, np.zeros((6, 6)), dpacked)
    rk.riccati_vertical_velocity(P, 1.0 / r_z, dpacked)
    A, C = _riccati_matrices(G, s, ar)
    C2 = np.vstack([C, np.eye(6)[1]])
    R_inv = np.diag([1.0 / r, 1.0 / r_z])
    ref = A @ P + P @ A.T + np.diag(q) - P @ C2.T @ R_inv @ C2 @ P
    got = np.zeros((6, 6))
    rk.unpack_covariance(dpacked, got)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_riccati_R3b_steady_state_is_the_algebraic_solution():
    """With h and hdot measured, the steady state of (R3)-(R3b) is scipy's CARE solution, and
    its gamma variance is below the altitude-only one."""
    G, r, r_z = 0.2, 1.6e-10, 1.5e-11
    A = np.array([[0.0, 1.0, 0.0], [0.0, -G, 1.0], [0.0, 0.0, 0.0]])   # y, gamma, d
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    Q = np.diag([0.0, 0.0, 2.5e-11])
    P3 = solve_continuous_are(A.T, C.T, Q, np.diag([r, r_z]))
    P1 = solve_continuous_are(A.T, C[:1].T, Q, np.array([[r]]))
    assert P3[1, 1] < 0.5 * P1[1, 1]
    assert np.abs(_reduced_riccati_derivative(P3, G, r, r_z)).max() < 1e-9 * np.abs(P3).max()


def test_vertical_velocity_injection_R2b_by_hand():
    P = np.zeros((6, 6))
    P[:, 1] = P[1, :] = [1e-10, 3e-10, 2e-10, 4e-12, 5e-9, -1e-13]
    w_z = 1.0 / 1.5e-11
    hdot, gh, V = 12.0, 0.001, 8000.0
    e = hdot / V - math.sin(gh)
    dh, dg, da, db, dd, dl = rk.vertical_velocity_injection(hdot, gh, V, P, w_z)
    assert dh == pytest.approx(V * 1e-10 * w_z * e)
    assert dg == pytest.approx(3e-10 * w_z * e)
    assert da == pytest.approx((2e-10 - 3e-10) * w_z * e)
    assert (db, dd, dl) == (pytest.approx(-1e-13 * w_z * e), pytest.approx(4e-12 * w_z * e),
                            pytest.approx(5e-9 * w_z * e))
    # a measured hdot equal to V sin(gamma_hat) leaves the estimates as they are
    assert rk.vertical_velocity_injection(V * math.sin(gh), gh, V, P, w_z) == (0.0,) * 6


def test_limited_command_filter_R4():
    # unlimited: the paper's linear filter w^2 (u - x) - 2 z w x'
    d1, d2 = rk.limited_command_filter(0.1, 0.3, 0.2, 10.0, 0.9, -1.0, 1.0, 100.0)
    assert (d1, d2) == (0.3, pytest.approx(100.0 * 0.1 - 18.0 * 0.3))
    # magnitude limit: the input is clipped to hi
    _, d2 = rk.limited_command_filter(0.0, 0.0, 5.0, 10.0, 0.9, -1.0, 1.0, 100.0)
    assert d2 == pytest.approx(100.0 * 1.0)
    # rate limit: w/(2 z) (u - x) clipped to 0.5, then 2 z w (0.5 - x')
    _, d2 = rk.limited_command_filter(0.0, 0.1, 1.0, 10.0, 0.9, -2.0, 2.0, 0.5)
    assert d2 == pytest.approx(18.0 * (0.5 - 0.1))


def test_compensation_R5_by_hand():
    assert rk.compensation_derivative(2.0, 0.5, 3.0, 0.7, 0.9, 0.1) == pytest.approx(
        -1.0 + 3.0 * (-0.2) + 0.3)


def test_governor_R6_transparent_and_bounded():
    # on the reference and unbounded: the acceleration is the reference's
    dx, dv, a, act = rk.governor_axis(10.0, 2.0, 10.0, 2.0, 0.7, 0.3, 1.0, -5.0, 5.0, -50.0, 50.0,
                                      2.0, 100.0)
    assert (dx, dv, a, act) == (2.0, 0.7, 0.7, 0.0)
    # off the reference: a0 = a_r + w^2 (x_r - x) + 2 z w (v_r - v)
    _, _, a, _ = rk.governor_axis(9.0, 1.0, 10.0, 2.0, 0.7, 0.3, 1.0, -5.0, 5.0, -50.0, 50.0, 2.0,
                                  100.0)
    assert a == pytest.approx(0.7 + 0.09 + 0.6)
    # acceleration bound
    _, _, a, act = rk.governor_axis(0.0, 0.0, 0.0, 0.0, 9.0, 0.3, 1.0, -5.0, 5.0, -50.0, 50.0,
                                    2.0, 100.0)
    assert (a, act) == (5.0, 1.0)
    # the catch-up term is clipped: 0.7 + clip(1.39, 0.5) = 1.2
    _, _, a, _ = rk.governor_axis(9.0, 1.0, 10.0, 2.0, 0.7, 0.3, 1.0, -5.0, 5.0, -50.0, 50.0, 2.0,
                                  0.5)
    assert a == pytest.approx(1.2)
    # rate bound approached with time constant tau: a <= (v_hi - v)/tau
    _, _, a, act = rk.governor_axis(0.0, 49.0, 0.0, 49.0, 3.0, 0.3, 1.0, -5.0, 5.0, -50.0, 50.0,
                                    2.0, 100.0)
    assert (a, act) == (0.5, 1.0)


def _catch_up(axis, x0, t_end=400.0, dt=0.01):
    """Integrate a governed axis (Euler) from rest at x0 towards a reference at rest at 0; the
    largest excursion beyond the reference."""
    x, v, over = x0, 0.0, 0.0
    for _ in range(int(t_end / dt)):
        _, a, _, _ = axis(x, v, 0.0, 0.0, 0.0, 0.15, 1.0, -33.0, 33.0, -600.0, 600.0, 2.0, 6.0)
        x, v = x + dt * v, v + dt * a
        over = max(over, -x * math.copysign(1.0, x0))
    return x, over


def test_governor_R6b_braking_curve():
    w, z, c = 0.15, 1.0, 6.0
    # beyond 4 z^2 c/w^2 (1067 ft) the closing rate is sqrt(c |e|), not w e/(2 z)
    _, _, a, _ = rk.governor_axis(-5000.0, 170.0, 0.0, 0.0, 0.0, w, z, -33.0, 33.0, -600.0,
                                  600.0, 2.0, c)
    assert a == pytest.approx(2.0 * z * w * (-170.0 + math.sqrt(c * 5000.0)))
    # continuous where the two meet, and the PD below it
    e_s = 4.0 * z * z * c / (w * w)
    for e in (e_s * (1.0 - 1e-9), e_s * (1.0 + 1e-9), 0.5 * e_s):
        v = w * e / (2.0 * z) - 5.0                    # a catch-up of 1.5 ft/s^2, not clipped
        _, _, a, _ = rk.governor_axis(-e, v, 0.0, 0.0, 0.0, w, z, -33.0, 33.0, -600.0,
                                      600.0, 2.0, c)
        assert a == pytest.approx(w * w * e - 2.0 * z * w * v, rel=1e-6)


def test_governor_R6b_long_catch_up_stops_at_the_reference():
    """10000 ft behind: the clipped PD (the governor before R6b) overshoots by thousands of feet
    (seed 1 draw 205: about 900 ft above the prefilter at the end of its catch-up); the braking curve
    arrives within a few feet."""
    def clipped_pd(x, v, x_r, v_r, a_r, omega, zeta, a_lo, a_hi, v_lo, v_hi, tau, catch_max):
        cu = omega * omega * (x_r - x) + 2.0 * zeta * omega * (v_r - v)
        a = a_r + min(max(cu, -catch_max), catch_max)
        a = max(min(a, (v_hi - v) / tau), (v_lo - v) / tau)
        return v, min(max(a, a_lo), a_hi), a, 1.0

    def pd_only(*args):
        return rk.governor_axis(*args, False)

    for x0 in (-10000.0, 10000.0):
        x, over = _catch_up(rk.governor_axis, x0)
        assert over < 20.0 and abs(x) < 1.0
        assert _catch_up(clipped_pd, x0)[1] > 1000.0
        assert _catch_up(pd_only, x0) == pytest.approx(_catch_up(clipped_pd, x0), abs=1e-6)


def test_dead_zone_R7():
    assert rk.dead_zone(0.3, 0.1) == pytest.approx(0.2)
    assert rk.dead_zone(-0.3, 0.1) == pytest.approx(-0.2)
    assert rk.dead_zone(0.05, 0.1) == 0.0


def test_projected_law_R8():
    theta = np.array([0.5, 1.0, -1.0])
    phi = np.array([0.2, 0.3, 0.5])
    d = np.zeros(3)
    n = rk.projected_law(theta, phi, 2.0, 3.0, 0.1, 1.0, 0.0, d)
    assert n == pytest.approx(0.38)
    # theta_i' = beta e phi_i/n - sigma theta_i, and 0 where on the bound pointing outward
    assert d[0] == pytest.approx(6.0 * 0.2 / 0.38 - 0.05)
    assert d[1] == 0.0                                   # at +1, rate > 0: projected
    assert d[2] == pytest.approx(6.0 * 0.5 / 0.38 + 0.1)  # at -1, rate > 0: inward, kept
    # with the normalized regressor, theta'^T phi = beta e - sigma theta^T phi (inside the box)
    theta = np.array([0.1, 0.2, 0.3])
    rk.projected_law(theta, phi, 2.0, 3.0, 0.1, 10.0, 0.0, d)
    assert d @ phi == pytest.approx(6.0 - 0.1 * theta @ phi)
    # an extra regressor energy enlarges the normalization
    assert rk.projected_law(theta, phi, 2.0, 3.0, 0.1, 10.0, 0.25, d) == pytest.approx(0.63)


def test_altitude_gain_factor_R10():
    f = rk.altitude_gain_factor
    assert f(0.0, 3.0, 3.0, 0.0, 1.5) == 1.0
    assert f(3.0, 3.0, 3.0, 0.0, 1.5) == 2.0
    assert f(-30.0, 3.0, 3.0, 0.0, 1.5) == 3.0          # no large-error taper
    # up to e_large unchanged, then the correction f e_h held at 3 x 8 ft, then the factor 1.5
    assert f(4.0, 3.0, 3.0, 8.0, 1.5) == pytest.approx(1.0 + 16.0 / 9.0)
    assert f(8.0, 3.0, 3.0, 8.0, 1.5) == 3.0
    assert f(-12.0, 3.0, 3.0, 8.0, 1.5) * 12.0 == pytest.approx(24.0)
    assert f(16.0, 3.0, 3.0, 8.0, 1.5) == pytest.approx(1.5)
    assert f(-300.0, 3.0, 3.0, 8.0, 1.5) == 1.5


def test_altitude_gain_taper_is_continuous_and_never_stiffer():
    """The large-error taper of (R10): the correction f(e) e is continuous in e, the factor never
    above the untapered one, and with a maximum at most the large-error factor (robust-ins) the
    factor is the untapered one exactly."""
    e = np.linspace(-60.0, 60.0, 24001)
    plain = np.array([rk.altitude_gain_factor(x, 3.0, 3.0, 0.0, 1.5) for x in e])
    taper = np.array([rk.altitude_gain_factor(x, 3.0, 3.0, 8.0, 1.5) for x in e])
    assert np.all(taper <= plain)
    # continuous: no step larger than the steepest slope of (1 + e^2/9) e below 3, 1 + 18/3 = 7
    assert np.abs(np.diff(taper * e)).max() < 7.0 * (e[1] - e[0]) * 1.01
    low = np.array([rk.altitude_gain_factor(x, 3.0, 1.5, 8.0, 1.5) for x in e])
    assert np.array_equal(low, [rk.altitude_gain_factor(x, 3.0, 1.5, 0.0, 1.5) for x in e])


def test_pitch_rate_predictor_R12():
    dq, dde = rk.pitch_rate_predictor(0.01, 0.1, 0.002, 1.5, -14.0, 0.12, 10.0, 30.0, 1.0)
    assert dq == pytest.approx(1.5 - 14.0 * 0.1 + 10.0 * 0.002)
    assert dde == pytest.approx(30.0 * 0.02)
    # a 0.2 rad command step asks 6 rad/s of the servo model: the rate limit holds it to 1.05
    rate = math.radians(60.0)
    for step in (0.2, -0.2):
        _, dde = rk.pitch_rate_predictor(0.0, 0.1, 0.0, 0.0, -14.0, 0.1 + step, 10.0, 30.0, rate)
        assert dde == pytest.approx(math.copysign(rate, step))


def test_engagement_boost_R12b_fades_to_one():
    """(R12b): ``factor`` at t = 0, linear to 1 at ``duration`` (by hand at a third), 1 after."""
    assert rk.engagement_boost(0.0, 4.0, 0.3) == 4.0
    assert rk.engagement_boost(0.1, 4.0, 0.3) == pytest.approx(3.0)
    assert rk.engagement_boost(0.3, 4.0, 0.3) == 1.0
    assert rk.engagement_boost(50.0, 4.0, 0.3) == 1.0
    assert rk.engagement_boost(0.0, 1.0, 0.3) == 1.0       # factor 1: no boost


def test_innovation_consistency_R3a():
    """(R3a): the averaged innovation follows its input with time constant tau; the excess is 0
    while m^2 stays below chi2 x its model variance (var_h + r_h/(2 tau)), grows linearly in m^2
    beyond (by hand) and is capped."""
    var_h, r_h, tau, chi2 = 0.04, 0.01, 0.5, 9.0
    var = var_h + r_h / (2.0 * tau)                          # 0.05 ft^2
    dm, excess = rk.innovation_consistency(0.0, 0.3, var_h, r_h, tau, chi2, 4.0)
    assert dm == pytest.approx(0.6) and excess == 0.0
    m_edge = math.sqrt(chi2 * var)                            # 3 sigma: 0.67 ft
    assert rk.innovation_consistency(0.99 * m_edge, 0.0, var_h, r_h, tau, chi2, 4.0)[1] == 0.0
    _, excess = rk.innovation_consistency(2.0 * m_edge, 0.0, var_h, r_h, tau, chi2, 4.0)
    assert excess == pytest.approx(3.0)
    _, excess = rk.innovation_consistency(-10.0 * m_edge, 0.0, var_h, r_h, tau, chi2, 4.0)
    assert excess == 4.0                                      # the cap, either sign


def test_velocity_observer_R13():
    dV, dphi = rk.velocity_observer(8000.2, 8000.0, 0.3, -12.0, 50.0, 0.4, 10.0, 0.1)
    assert dV == pytest.approx(-12.0 + 15.0 + 2.0)
    assert dphi == pytest.approx(1.0)


def test_alpha_filter_schedule_R4a_between_its_bandwidths():
    """(R4a): omega_settled at a learnt lift residual, omega_fast at or above sd_ref, linear in
    the variance between (by hand: a quarter of sd_ref^2 -> a quarter of the way)."""
    fast, settled, sd = 9.0, 4.0, 3e-4
    assert rk.alpha_filter_omega(0.0, fast, settled, sd) == settled
    assert rk.alpha_filter_omega(sd * sd, fast, settled, sd) == pytest.approx(fast)
    assert rk.alpha_filter_omega(9.0 * sd * sd, fast, settled, sd) == pytest.approx(fast)
    assert rk.alpha_filter_omega(0.25 * sd * sd, fast, settled, sd) == pytest.approx(
        settled + 0.25 * (fast - settled))
    assert rk.alpha_filter_omega(-1e-12, fast, settled, sd) == settled   # round-off below 0


def test_predictor_gains_R12a_scheduled_and_damped():
    """(R12a): the settled pair once the lift is learnt, ``factor`` x the bandwidth (beta x
    factor^2) at or above sd_ref, by hand in between; the damping l/(2 sqrt(beta)) never moves."""
    sd, l_q, beta_q, k = 3e-4, 10.0, 25.0, 2.0
    assert rk.predictor_gains(0.0, sd, l_q, beta_q, k) == (l_q, beta_q)
    assert rk.predictor_gains(-1e-12, sd, l_q, beta_q, k) == (l_q, beta_q)   # round-off below 0
    l, b = rk.predictor_gains(4.0 * sd * sd, sd, l_q, beta_q, k)
    assert (l, b) == (pytest.approx(20.0), pytest.approx(100.0))
    l, b = rk.predictor_gains(0.5 * sd * sd, sd, l_q, beta_q, k)         # k = 1.5 by hand
    assert (l, b) == (pytest.approx(15.0), pytest.approx(56.25))
    for P in (0.0, 0.3 * sd * sd, sd * sd):
        l, b = rk.predictor_gains(P, sd, l_q, beta_q, 3.0)
        assert l / (2.0 * math.sqrt(b)) == pytest.approx(l_q / (2.0 * math.sqrt(beta_q)))
    # factor 1: the schedule is off
    assert rk.predictor_gains(sd * sd, sd, l_q, beta_q, 1.0) == (l_q, beta_q)
    # a boost (R12b) multiplies the scheduled pair, beta with its square (by hand: 2 x 3)
    l, b = rk.predictor_gains(4.0 * sd * sd, sd, l_q, beta_q, k, 3.0)
    assert (l, b) == (pytest.approx(60.0), pytest.approx(900.0))
    # the predictor-learning pair is the double pole -l/2 of s^2 + l s + beta (critically damped)
    l, b = rk.predictor_gains(sd * sd, sd, l_q, beta_q, k)
    assert np.allclose(np.roots([1.0, l, b]), [-l / 2.0, -l / 2.0], atol=1e-6)


def test_trim_alpha_bounds_R4b_by_hand():
    d = math.radians
    g_q = -14.0                                # rad/s^2 per rad of elevator
    M_alpha = 63.0                             # rad/s^2 per rad: k_t = 4.5 deg per deg
    alpha, de_lo, de_hi, m = d(1.25), d(-20.0), d(20.0), d(3.0)
    lo, hi = d(-1.0), d(6.0)
    # trim at 8 deg: the range reaches (17 - 8)/4.5 = 2 deg up and (8 + 17)/4.5 down (cut at -1)
    F = -g_q * d(8.0)
    a_lo, a_hi = rk.trim_alpha_bounds(alpha, F, M_alpha, g_q, de_lo, de_hi, m, lo, hi, 0.5)
    assert a_hi == pytest.approx(d(1.25 + 2.0), rel=1e-12)
    assert a_lo == lo
    # trim at 17 deg (the limit less the margin): alpha_c may not rise, at 19 deg it must fall
    F = -g_q * d(17.0)
    assert rk.trim_alpha_bounds(alpha, F, M_alpha, g_q, de_lo, de_hi, m, lo, hi, 0.5)[1] == \
        pytest.approx(alpha, rel=1e-12)
    F = -g_q * d(19.0)
    assert rk.trim_alpha_bounds(alpha, F, M_alpha, g_q, de_lo, de_hi, m, lo, hi, 0.5)[1] == \
        pytest.approx(d(1.25 - 2.0 / 4.5), rel=1e-12)
    # a trim beyond the fixed limits: both bounds on the nearer fixed limit
    a_lo, a_hi = rk.trim_alpha_bounds(d(-3.0), -g_q * d(19.0), M_alpha, g_q, de_lo, de_hi, m, lo,
                                      hi, 0.5)
    assert a_lo == a_hi == lo
    # a stable or neutral pitch (k_t below slope_min): the fixed limits only
    assert rk.trim_alpha_bounds(alpha, F, -1.0, g_q, de_lo, de_hi, m, lo, hi, 0.5) == (lo, hi)


def test_fuel_bounds_R4c_by_hand():
    d = math.radians
    g_q = -14.0                                # rad/s^2 per rad of elevator
    M_phi = 0.7                                # rad/s^2 per unit phi: k_p = 2.86 deg per unit phi
    k_p = math.degrees(-M_phi / g_q)
    phi_m, de_lo, de_hi, lo, hi = 0.8, d(-20.0), d(20.0), 0.05, 1.2
    # a demand inside the limits: phi may rise until the demand reaches the limit
    p_lo, p_hi = rk.fuel_bounds(phi_m, d(19.0), M_phi, g_q, de_lo, de_hi, 0.0, lo, hi, 1e-3)
    assert p_hi == pytest.approx(phi_m + 1.0 / k_p, rel=1e-12) and p_lo == lo
    # the law asks for 21 deg of nose-down elevator: the thrust is cut by 1 deg's worth
    p_lo, p_hi = rk.fuel_bounds(phi_m, d(21.0), M_phi, g_q, de_lo, de_hi, 0.0, lo, hi, 1e-3)
    assert p_hi == pytest.approx(phi_m - 1.0 / k_p, rel=1e-12) and p_lo == lo
    # a margin moves the bound by margin / k_p
    p_hi_m = rk.fuel_bounds(phi_m, d(21.0), M_phi, g_q, de_lo, de_hi, d(1.0), lo, hi, 1e-3)[1]
    assert p_hi_m == pytest.approx(p_hi - 1.0 / k_p, rel=1e-12)
    # far beyond the limit: the lower fuel limit; nose-up beyond the other limit: more thrust
    assert rk.fuel_bounds(phi_m, d(40.0), M_phi, g_q, de_lo, de_hi, 0.0, lo, hi, 1e-3) == (lo, lo)
    p_lo, p_hi = rk.fuel_bounds(phi_m, d(-20.5), M_phi, g_q, de_lo, de_hi, 0.0, lo, hi, 1e-3)
    assert p_lo == pytest.approx(phi_m + 0.5 / k_p, rel=1e-12) and p_hi == hi
    # thrust without pitching moment: the fuel limits only
    assert rk.fuel_bounds(phi_m, d(25.0), 0.0, g_q, de_lo, de_hi, 0.0, lo, hi, 1e-3) == (lo, hi)


@pytest.mark.parametrize("alpha_deg, phi, de_deg", [(1.25, 0.2, 8.0), (3.0, 0.9, 15.0),
                                                    (-0.5, 0.05, -5.0)])
def test_fuel_moment_slope_is_the_thrust_line_of_the_velocity_gain(alpha_deg, phi, de_deg):
    """(R4c) takes the moment's slope in phi as z_T m g_V/Iyy: f_q of (16), quasi-static bending
    included, differenced in phi at two fuel ratios, gives the same slope."""
    from fahv.control.model import control_gains_at, control_oriented_model_at
    from fahv.vehicle.parameters import I_IYY, I_M, I_ZT

    p = default_parameters().to_array()
    V, h = 7846.4, 85000.0
    qS = dynamic_pressure_area(V, h, p)
    a, de = math.radians(alpha_deg), math.radians(de_deg)
    f_q = [control_oriented_model_at(qS, V, a, 0.0, ph, de, True, p)[2] for ph in (phi, phi + 0.5)]
    g_V = control_gains_at(qS, V, a, p)[0]
    assert (f_q[1] - f_q[0]) / 0.5 == pytest.approx(p[I_ZT] * p[I_M] * g_V / p[I_IYY], rel=1e-9)
