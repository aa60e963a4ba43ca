"""Atmosphere, forces and moments of the FAHV, equations (7)-(11), as compiled kernels.

Every kernel takes the flat parameter array ``p`` of :mod:`fahv.vehicle.parameters` last. The
bending vector ``eta`` of (7)-(11) is contracted with the modal displacements ``[eta1, eta2, eta3]``
(the rate entries of the paper's 6-vectors are zero).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fahv.vehicle.parameters import (
    I_CBAR, I_CD_0, I_CD_A, I_CD_A2, I_CD_DC, I_CD_DC2, I_CD_DE, I_CD_DE2, I_CD_ETA, I_CL_0,
    I_CL_A, I_CL_DC, I_CL_DE, I_CL_ETA, I_CM_0, I_CM_A, I_CM_A2, I_CM_DC, I_CM_DE, I_CM_ETA,
    I_CT_0, I_CT_A, I_CT_A2, I_CT_A3, I_CT_ETA, I_CT_PHI_0, I_CT_PHI_A, I_CT_PHI_A2,
    I_CT_PHI_A3, I_H0, I_HS, I_N_0, I_N_A, I_N_A2, I_N_DC, I_N_DE, I_N_ETA, I_RHO0, I_S, I_ZT,
)

__all__ = ["density", "dynamic_pressure", "thrust_coefficients", "forces_and_moments",
           "aero_forces"]


@njit(cache=True)
def density(h, p):
    """Air density rho(h) = rho0 exp(-(h - h0)/hs), slug/ft^3."""
    return p[I_RHO0] * math.exp(-(h - p[I_H0]) / p[I_HS])


@njit(cache=True)
def dynamic_pressure(V, h, p):
    """Dynamic pressure qbar = rho(h) V^2 / 2, lbf/ft^2."""
    return 0.5 * density(h, p) * V * V


@njit(cache=True)
def thrust_coefficients(alpha, p):
    """(CT_phi(alpha), CT(alpha)): the cubic thrust polynomials of (7)."""
    ct_phi = ((p[I_CT_PHI_A3] * alpha + p[I_CT_PHI_A2]) * alpha + p[I_CT_PHI_A]) * alpha + p[I_CT_PHI_0]
    ct = ((p[I_CT_A3] * alpha + p[I_CT_A2]) * alpha + p[I_CT_A]) * alpha + p[I_CT_0]
    return ct_phi, ct


@njit(cache=True)
def forces_and_moments(V, h, alpha, phi, delta_e, delta_c, eta1, eta2, eta3, p):
    """Thrust, drag, lift, pitching moment and generalized forces, equations (7)-(11).

    Returns
    -------
    (T, D, L, M, N1, N2, N3) : tuple of float
        T, D, L in lbf/ft, M in lbf ft/ft, N_i the modal generalized forces.
    """
    qbar = dynamic_pressure(V, h, p)
    qS = qbar * p[I_S]
    a2 = alpha * alpha
    ct_phi, ct = thrust_coefficients(alpha, p)
    ct_eta = p[I_CT_ETA] * eta1 + p[I_CT_ETA + 1] * eta2 + p[I_CT_ETA + 2] * eta3
    T = qS * (ct_phi * phi + ct + ct_eta)                                                    # (7)
    cd = (p[I_CD_A2] * a2 + p[I_CD_A] * alpha + p[I_CD_DE2] * delta_e * delta_e
          + p[I_CD_DE] * delta_e + p[I_CD_DC2] * delta_c * delta_c + p[I_CD_DC] * delta_c
          + p[I_CD_0] + p[I_CD_ETA] * eta1 + p[I_CD_ETA + 1] * eta2 + p[I_CD_ETA + 2] * eta3)
    D = qS * cd                                                                              # (8)
    cl = (p[I_CL_A] * alpha + p[I_CL_DE] * delta_e + p[I_CL_DC] * delta_c + p[I_CL_0]
          + p[I_CL_ETA] * eta1 + p[I_CL_ETA + 1] * eta2 + p[I_CL_ETA + 2] * eta3)
    L = qS * cl                                                                              # (9)
    cm = (p[I_CM_A2] * a2 + p[I_CM_A] * alpha + p[I_CM_DE] * delta_e + p[I_CM_DC] * delta_c
          + p[I_CM_0] + p[I_CM_ETA] * eta1 + p[I_CM_ETA + 1] * eta2 + p[I_CM_ETA + 2] * eta3)
    M = p[I_ZT] * T + qS * p[I_CBAR] * cm                                                    # (10)
    N1 = _generalized_force(0, qS, alpha, a2, delta_e, delta_c, eta1, eta2, eta3, p)          # (11)
    N2 = _generalized_force(1, qS, alpha, a2, delta_e, delta_c, eta1, eta2, eta3, p)
    N3 = _generalized_force(2, qS, alpha, a2, delta_e, delta_c, eta1, eta2, eta3, p)
    return T, D, L, M, N1, N2, N3


@njit(cache=True, inline="always")
def _generalized_force(i, qS, alpha, a2, delta_e, delta_c, eta1, eta2, eta3, p):
    return qS * (p[I_N_A2 + i] * a2 + p[I_N_A + i] * alpha + p[I_N_DE + i] * delta_e
                 + p[I_N_DC + i] * delta_c + p[I_N_0 + i]
                 + p[I_N_ETA + 3 * i] * eta1 + p[I_N_ETA + 3 * i + 1] * eta2
                 + p[I_N_ETA + 3 * i + 2] * eta3)


def aero_forces(V, h, alpha, phi, delta_e, delta_c, eta, p):
    """Python wrapper of :func:`forces_and_moments` returning a dict (T, D, L, M, N)."""
    T, D, L, M, n1, n2, n3 = forces_and_moments(float(V), float(h), float(alpha), float(phi),
                                                float(delta_e), float(delta_c), float(eta[0]),
                                                float(eta[1]), float(eta[2]), np.asarray(p, float))
    return {"T": T, "D": D, "L": L, "M": M, "N": np.array([n1, n2, n3])}
