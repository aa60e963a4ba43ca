"""Test helpers: the reference flight conditions of docs/vehicle.md and an independent, plain-numpy
implementation of equations (1)-(11).

(Imported as a top-level module: ``tests/vehicle`` has no ``__init__.py`` on purpose, because a
package ``tests/control`` on ``sys.path`` would shadow python-control.)

Written from the equations in docs/vehicle.md and the comments of ``fahv-parameters.toml`` only,
reading coefficients by name (not through the flat array or its index constants). Every operation
is complex-safe, so the complex-step derivative ``Im f(z + i h) / h`` gives the exact Jacobian to
rounding, a reference for the finite-difference linearisation.
"""

from __future__ import annotations

import numpy as np

#: The reference flight conditions (docs/vehicle.md, "Trim, linearisation, poles").
V_REF, H_REF = 7846.4, 85000.0
V_RIGID = 7702.0808


def ref_forces(V, h, alpha, phi, delta_e, delta_c, eta, P):
    """(T, D, L, M, N) of (7)-(11), with ``P`` a VehicleParameters."""
    v = P.values
    eta = np.asarray(eta)
    rho = v["rho0"] * np.exp(-(h - v["h0"]) / v["hs"])
    qbar = 0.5 * rho * V**2
    qS = qbar * v["S"]
    a = alpha
    ct_phi = v["CT_phi_a3"] * a**3 + v["CT_phi_a2"] * a**2 + v["CT_phi_a"] * a + v["CT_phi_0"]
    ct = v["CT_a3"] * a**3 + v["CT_a2"] * a**2 + v["CT_a"] * a + v["CT_0"]
    T = qS * (ct_phi * phi + ct + np.dot(v["CT_eta"], eta))
    CD = (v["CD_a2"] * a**2 + v["CD_a"] * a + v["CD_de2"] * delta_e**2 + v["CD_de"] * delta_e
          + v["CD_dc2"] * delta_c**2 + v["CD_dc"] * delta_c + v["CD_0"] + np.dot(v["CD_eta"], eta))
    CL = (v["CL_a"] * a + v["CL_de"] * delta_e + v["CL_dc"] * delta_c + v["CL_0"]
          + np.dot(v["CL_eta"], eta))
    CM = (v["CM_a2"] * a**2 + v["CM_a"] * a + v["CM_de"] * delta_e + v["CM_dc"] * delta_c
          + v["CM_0"] + np.dot(v["CM_eta"], eta))
    D = qS * CD
    L = qS * CL
    M = v["zT"] * T + qS * v["cbar"] * CM
    N_eta = np.reshape(v["N_eta"], (3, 3))
    N = qS * (np.asarray(v["N_a2"]) * a**2 + np.asarray(v["N_a"]) * a
              + np.asarray(v["N_de"]) * delta_e + np.asarray(v["N_dc"]) * delta_c
              + np.asarray(v["N_0"]) + N_eta @ eta)
    return T, D, L, M, N


def ref_rhs(x, u, P):
    """State derivative of (1)-(6), ganged canard ``delta_c = k_ec delta_e``."""
    V, h, gamma, alpha, q = x[0], x[1], x[2], x[3], x[4]
    eta = np.array([x[5], x[7], x[9]])
    etadot = np.array([x[6], x[8], x[10]])
    phi, delta_e = u[0], u[1]
    delta_c = P.k_ec * delta_e
    T, D, L, M, N = ref_forces(V, h, alpha, phi, delta_e, delta_c, eta, P)
    m, g, Iyy = P["m"], P["g"], P["Iyy"]
    zeta = np.asarray(P["zeta"])
    omega = np.asarray(P["omega"])
    Vdot = (T * np.cos(alpha) - D) / m - g * np.sin(gamma)
    hdot = V * np.sin(gamma)
    gammadot = (L + T * np.sin(alpha)) / (m * V) - g * np.cos(gamma) / V
    alphadot = q - gammadot
    qdot = M / Iyy
    etaddot = -2.0 * zeta * omega * etadot - omega**2 * eta + N
    out = [Vdot, hdot, gammadot, alphadot, qdot]
    for i in range(3):
        out += [etadot[i], etaddot[i]]
    return np.array(out)


def complex_step_jacobian(x, u, P, h=1e-30):
    """Exact (to rounding) Jacobians (A, B) of :func:`ref_rhs` by the complex step."""
    z = np.concatenate([np.asarray(x, float), np.asarray(u, float)]).astype(complex)
    J = np.empty((11, 13))
    for j in range(13):
        zz = z.copy()
        zz[j] += 1j * h
        J[:, j] = ref_rhs(zz[:11], zz[11:], P).imag / h
    return J[:, :11], J[:, 11:]
