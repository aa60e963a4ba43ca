"""Each control law against a hand-evaluated case, and the whole control chain of the compiled
controller kernel against an independent pure-Python evaluation of (12)-(43)."""

import math

import numpy as np
import pytest

from fahv.control.adaptive import adaptive_law
from fahv.control.backstepping import (alpha_virtual, elevator_law, gamma_virtual, q_virtual,
                                       velocity_law)
from fahv.control.filters import second_order_filter
from fahv.control.model import control_gains, control_oriented_model, quasi_static_eta
from fahv.control.observer import observer_derivatives
from fahv.control import fuzzy_backstepping as fb
from fahv.sim import loop as lp
from fahv.sim.run import prepare
from fahv.sim.scenario import paper_scenario
from fahv.vehicle.parameters import default_parameters


def test_gamma_virtual_eq35():
    # (35): (-2.5 * 4 + 100) / 8000 = 0.01125
    assert gamma_virtual(8000.0, 4.0, 100.0, 2.5) == pytest.approx(0.01125, rel=1e-15)


def test_alpha_virtual_eq36():
    e_gamma, e_h, V, hdot, gamma_hat, gdc, F, g, k_g, k_o, eb, kappa, Vbar = (
        1e-3, 2.0, 8000.0, 40.0, 4e-3, 1e-4, -3e-3, 0.14, 4.0, 10.0, 0.01, 1.0, 1e4)
    # by hand: -4e-3 + 3e-3 - 10*(0.005 - 0.004) + 1e-4 - 0.01*tanh(1e-5) - 8000*2/1e8
    num = -4e-3 + 3e-3 - 1e-2 + 1e-4 - 0.01 * math.tanh(1e-5) - 1.6e-4
    assert alpha_virtual(e_gamma, e_h, V, hdot, gamma_hat, gdc, F, g, k_g, k_o, eb, kappa,
                         Vbar) == pytest.approx(num / 0.14, rel=1e-13)


def test_q_virtual_eq38():
    # -1*2e-3 - (-1e-3) + 0.14*0.02 + 5e-4 - 0.01 tanh(2e-5) - 0.14*1e-3
    val = -2e-3 + 1e-3 + 2.8e-3 + 5e-4 - 0.01 * math.tanh(2e-5) - 1.4e-4
    assert q_virtual(2e-3, 1e-3, 0.02, 5e-4, -1e-3, 0.14, 1.0, 0.01, 1.0) == pytest.approx(
        val, rel=1e-13)


def test_elevator_law_eq40():
    # (-40*0.01 - 0.5 + 0.2 - 0.1 tanh(0.001) - 2e-3) / (-3.0)
    val = (-0.4 - 0.5 + 0.2 - 0.1 * math.tanh(1e-3) - 2e-3) / -3.0
    assert elevator_law(0.01, 2e-3, 0.2, 0.5, -3.0, 40.0, 0.1, 1.0) == pytest.approx(val, rel=1e-13)


def test_velocity_law_eq42():
    # (-2*0.5 - (-1.0) + 3.0 - 1*tanh(0.5)) / 12
    val = (-1.0 + 1.0 + 3.0 - math.tanh(0.5)) / 12.0
    assert velocity_law(0.5, 3.0, -1.0, 12.0, 2.0, 1.0, 1.0) == pytest.approx(val, rel=1e-14)


def test_observer_eq27_28():
    gd, ad = observer_derivatives(0.001, 0.02, 8000.0, 16.0, 0.003, -0.002, 0.004, 0.15, 10.0)
    assert gd == pytest.approx(-0.002 + 0.15 * 0.02 + 10.0 * (0.002 - 0.001), rel=1e-14)
    assert ad == pytest.approx(0.004 - 0.15 * 0.02 + 0.003, rel=1e-14)


def test_adaptive_law_sigma_modification():
    theta = np.array([0.5, -0.2, 0.0])
    phi = np.array([0.2, 0.3, 0.5])
    out = np.empty(3)
    adaptive_law(theta, phi, 0.1, 2.0, 0.1, 0.05, out)
    np.testing.assert_allclose(out, 2.0 * 0.1 * phi - 0.1 * (theta - 0.05), rtol=1e-15)


def test_second_order_filter():
    xd, xdd = second_order_filter(1.0, 0.5, 3.0, 20.0, 0.9)
    assert xd == 0.5
    assert xdd == pytest.approx(400.0 * 2.0 - 2 * 0.9 * 20.0 * 0.5, rel=1e-15)


def test_quasi_static_eta_matches_the_open_loop_trim():
    """At the nominal trim the quasi-static deflection is the trim's static eta."""
    from fahv.vehicle.trim import trim_level

    p = default_parameters()
    tr = trim_level(7846.4, 85000.0, p)
    pa = p.to_array()
    rho = pa[cl_index("rho0")] * math.exp(-(85000.0 - pa[cl_index("h0")]) / pa[cl_index("hs")])
    qS = 0.5 * rho * 7846.4 ** 2 * pa[cl_index("S")]
    eta = quasi_static_eta(qS, tr.alpha, tr.delta_e, tr.delta_c, pa)
    np.testing.assert_allclose(eta, tr.eta, rtol=1e-10)


def cl_index(name):
    from fahv.vehicle.parameters import LAYOUT
    return LAYOUT[name].start


def _hand_control_chain(xc, meas, ref, p, c, y):
    """Independent pure-Python evaluation of (12)-(42) for one controller state.

    ``y`` = fuzzy outputs (V, gamma, alpha, q) taken from the kernel (the fuzzy library is tested
    on its own). Returns phi, delta_e (saturated), alpha_d, q_d, gamma_d.
    """
    P = {n: p[cl_index(n)] for n in ("m", "Iyy", "S", "cbar", "zT", "g", "rho0", "h0", "hs",
                                     "CL_a", "CL_0", "CL_de", "CL_dc", "CM_a2", "CM_a", "CM_0",
                                     "CM_de", "CM_dc", "CD_a2", "CD_a", "CD_de2", "CD_de", "CD_0",
                                     "CD_dc2", "CD_dc", "k_ec")}
    vec = lambda n: p[cl_index(n):cl_index(n) + 3]
    C = {n: c[i] for i, n in enumerate(fb.PARAMETER_NAMES)}
    V, h, q = meas[0], meas[1], meas[2]
    Vd, Vdd, hd, hdd = ref[0], ref[1], ref[3], ref[4]
    hdot = xc[fb.C_HDOT_F]
    gh, ah = xc[fb.C_GAMMA_HAT], xc[fb.C_ALPHA_HAT]
    gc, gcd, ac, acd, qc, qcd = xc[fb.C_GAMMA_C:fb.C_QDOT_C + 1]
    rho = P["rho0"] * math.exp(-(h - P["h0"]) / P["hs"])
    qS = 0.5 * rho * V * V * P["S"]
    a = ah
    ctphi = np.polyval([p[cl_index("CT_phi_a3")], p[cl_index("CT_phi_a2")], p[cl_index("CT_phi_a")],
                        p[cl_index("CT_phi_0")]], a)
    ct = np.polyval([p[cl_index("CT_a3")], p[cl_index("CT_a2")], p[cl_index("CT_a")],
                     p[cl_index("CT_0")]], a)
    gV = qS / P["m"] * ctphi
    gg = qS * P["CL_a"] / (P["m"] * V)
    gq = qS * P["cbar"] / P["Iyy"] * (P["CM_de"] + P["k_ec"] * P["CM_dc"])
    omega2 = vec("omega") ** 2
    Na = vec("N_a")

    def model(phi, de):
        dc = P["k_ec"] * de
        eta = qS * Na * a / omega2  # N_a2 = N_de = N_dc = N_0 = N_eta = 0 in the default set
        cd = (P["CD_a2"] * a * a + P["CD_a"] * a + P["CD_de2"] * de * de + P["CD_de"] * de
              + P["CD_dc2"] * dc * dc + P["CD_dc"] * dc + P["CD_0"] + vec("CD_eta") @ eta)
        ctt = ct + vec("CT_eta") @ eta
        fV = qS / P["m"] * (ctt - cd) - P["g"] * gh
        fg = qS / (P["m"] * V) * (P["CL_de"] * de + P["CL_dc"] * dc + P["CL_0"]
                                  + vec("CL_eta") @ eta) - P["g"] / V
        fq = qS / P["Iyy"] * (P["zT"] * (ctphi * phi + ctt) + P["cbar"] * (
            P["CM_a2"] * a * a + P["CM_a"] * a + P["CM_0"] + vec("CM_eta") @ eta))
        return fV, fg, fq

    e_V, e_h = V - Vd, h - hd
    e_g, e_a, e_q = gh - gc, ah - ac, q - qc
    gamma_d = (-C["k_h"] * e_h + hdd) / V
    phi = min(max(0.2, C["phi_min"]), C["phi_max"])
    de = 0.0
    for _ in range(int(C["passes"])):
        fV, fg, fq = model(phi, de)
        Fg, Fa, Fq = fg + y[1], -fg + y[2], fq + y[3]
        alpha_d = (-C["k_gamma"] * e_g - Fg - C["k_o"] * (hdot / V - gh) + gcd
                   - C["eb_gamma"] * math.tanh(C["eb_gamma"] * e_g / C["kappa"])
                   - V * e_h / C["V_bar"] ** 2) / gg
        q_d = (-C["k_alpha"] * e_a - Fa + gg * ah + acd
               - C["eb_alpha"] * math.tanh(C["eb_alpha"] * e_a / C["kappa"]) - gg * e_g)
        de_cmd = (-C["k_q"] * e_q - Fq + qcd - C["eb_q"] * math.tanh(C["eb_q"] * e_q / C["kappa"])
                  - e_a) / gq
        de = min(max(de_cmd, C["de_min"]), C["de_max"])
        fV, _, _ = model(phi, de)
        phi_cmd = (-C["k_V"] * e_V - (fV + y[0]) + Vdd
                   - C["eb_V"] * math.tanh(C["eb_V"] * e_V / C["kappa"])) / gV
        phi = min(max(phi_cmd, C["phi_min"]), C["phi_max"])
    return phi, de, alpha_d, q_d, gamma_d


def _kernel_inputs(run):
    xc = run.z0[lp.Z_CTRL:].copy()
    meas = np.array([run.z0[0], run.z0[1], run.z0[4], 0.0])
    ref = np.array([run.z0[lp.Z_REF], run.z0[lp.Z_REF + 1], 0.0, run.z0[lp.Z_REF + 2],
                    run.z0[lp.Z_REF + 3], 0.0])
    return xc, meas, ref


def _kernel(run, xc, meas, ref, pc=None):
    pc = run.ctrl[0] if pc is None else pc
    u = np.zeros(2)
    dxc = np.zeros_like(xc)
    diag = np.zeros(len(fb.DIAG_NAMES))
    work = np.zeros(int(run.blocks[4][lp.LP_N_WORK]))
    fb.fuzzy_backstepping_step(1.0, xc, meas, ref, pc, run.ctrl[1], work, u, dxc, diag)
    return u, dxc, (lambda n: diag[fb.DIAG_NAMES.index(n)])


def test_controller_kernel_control_chain_matches_hand_evaluation():
    run = prepare(scenario=paper_scenario(seed=3))
    xc, meas, ref = _kernel_inputs(run)
    rng = np.random.default_rng(0)
    # move away from the initial equilibrium: errors in every loop
    meas[0] += 3.0
    meas[1] -= 20.0
    meas[2] += 0.002
    xc[fb.C_GAMMA_HAT] += 1e-3
    xc[fb.C_ALPHA_HAT] += 2e-3
    xc[fb.C_HDOT_F] = 15.0
    xc[fb.C_GAMMADOT_C] = 1e-4
    xc[fb.C_ALPHADOT_C] = -2e-4
    xc[fb.C_QDOT_C] = 1e-3
    xc[fb.C_THETA:] += 0.01 * rng.standard_normal(xc.size - fb.C_THETA)
    u, dxc, D = _kernel(run, xc, meas, ref)
    y = [D(f"fuzzy_{k}") for k in ("V", "gamma", "alpha", "q")]
    phi, de, alpha_d, q_d, gamma_d = _hand_control_chain(xc, meas, ref, run.vehicle.to_array(),
                                                         run.ctrl[0], y)
    assert D("gamma_d") == pytest.approx(gamma_d, rel=1e-12)
    assert D("alpha_d") == pytest.approx(alpha_d, rel=1e-10)
    assert D("q_d") == pytest.approx(q_d, rel=1e-10, abs=1e-14)
    # the commands are unlimited here; the fixed point used the limited values
    assert min(max(u[1], run.ctrl[0][fb.P_DE_MIN]), run.ctrl[0][fb.P_DE_MAX]) == pytest.approx(
        de, rel=1e-10)
    assert min(max(u[0], run.ctrl[0][fb.P_PHI_MIN]), run.ctrl[0][fb.P_PHI_MAX]) == pytest.approx(
        phi, rel=1e-10)
    # observer and adaptive-law derivatives use the same F_hat
    assert dxc[fb.C_ALPHA_HAT] == pytest.approx(
        D("F_hat_alpha") - D("g_gamma") * xc[fb.C_ALPHA_HAT] + meas[2], rel=1e-12)


def test_joint_solution_of_40_and_42_converges():
    """More fixed-point passes do not change the inputs beyond the contraction's residue."""
    run = prepare(scenario=paper_scenario())
    xc, meas, ref = _kernel_inputs(run)
    meas[0] += 5.0
    meas[2] += 0.003
    out = []
    for passes in (4, 30):
        pc = run.ctrl[0].copy()
        pc[fb.P_PASSES] = passes
        u, _, _ = _kernel(run, xc, meas, ref, pc)
        out.append((u[0], u[1]))
    assert out[0][0] == pytest.approx(out[1][0], rel=1e-6)
    assert out[0][1] == pytest.approx(out[1][1], rel=1e-6)


def test_control_gains_signs():
    p = default_parameters().to_array()
    g_V, g_gamma, g_q = control_gains(7846.4, 85000.0, 0.0219, p)
    assert g_V > 0 and g_gamma > 0 and g_q < 0
    # g_gamma ~ 0.142 1/s at the initial point (SPEC 4.2: ~7 s time constant)
    assert g_gamma == pytest.approx(0.1422, rel=2e-3)


def test_control_oriented_model_at_trim_balances():
    """At the nominal trim the control-oriented model with quasi-static bending reproduces the
    truth's balance except for what Assumptions 1-2 drop: gammadot misses exactly T sin(alpha)/(mV)
    (about 1 % of f_gamma here), Vdot the (1 - cos alpha) thrust."""
    from fahv.vehicle.forces import aero_forces
    from fahv.vehicle.trim import trim_level

    par = default_parameters()
    tr = trim_level(7846.4, 85000.0, par)
    p = par.to_array()
    f_V, f_gamma, f_q, *_ = control_oriented_model(7846.4, 85000.0, tr.alpha, 0.0, tr.phi,
                                                   tr.delta_e, True, p)
    g_V, g_gamma, g_q = control_gains(7846.4, 85000.0, tr.alpha, p)
    T = aero_forces(7846.4, 85000.0, tr.alpha, tr.phi, tr.delta_e, tr.delta_c, tr.eta, p)["T"]
    m = par["m"]
    assert f_gamma + g_gamma * tr.alpha == pytest.approx(-T * math.sin(tr.alpha) / (m * 7846.4),
                                                         rel=1e-8)
    assert f_V + g_V * tr.phi == pytest.approx(T * (1 - math.cos(tr.alpha)) / m, rel=1e-6)
    assert abs(f_q + g_q * tr.delta_e) < 1e-10
