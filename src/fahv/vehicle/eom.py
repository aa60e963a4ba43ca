"""The 11-state longitudinal equations of motion (1)-(6), with the ganged canard.

State order (:data:`STATE_NAMES`): ``[V, h, gamma, alpha, q, eta1, eta1dot, eta2, eta2dot, eta3,
eta3dot]`` in ft/s, ft, rad, rad, rad/s and modal coordinates. Inputs ``[phi, delta_e]``: the fuel
equivalence ratio and the elevator deflection (rad); the canard follows as
``delta_c = k_ec * delta_e`` with ``k_ec`` stored in the parameter array (nominal value).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fahv.vehicle.forces import forces_and_moments
from fahv.vehicle.parameters import I_G, I_IYY, I_K_EC, I_M, I_OMEGA, I_ZETA

__all__ = ["STATE_NAMES", "INPUT_NAMES", "N_STATES", "plant_rhs", "plant_rhs_gust",
           "plant_derivatives"]

STATE_NAMES = ("V", "h", "gamma", "alpha", "q", "eta1", "eta1dot", "eta2", "eta2dot", "eta3",
               "eta3dot")
INPUT_NAMES = ("phi", "delta_e")
N_STATES = 11


@njit(cache=True)
def plant_rhs(x, phi, delta_e, p, dx):
    """Write the state derivative of equations (1)-(6) into ``dx``; ganged canard.

    Parameters
    ----------
    x : ndarray (11,)
        Plant state, see :data:`STATE_NAMES`.
    phi, delta_e : float
        Fuel equivalence ratio and elevator deflection (rad).
    p : ndarray
        Flat parameter array (:meth:`VehicleParameters.to_array`), possibly perturbed.
    dx : ndarray (11,)
        Output.
    """
    plant_rhs_gust(x, phi, delta_e, 0.0, p, dx)


@njit(cache=True)
def plant_rhs_gust(x, phi, delta_e, alpha_w, p, dx):
    """Equations (1)-(6) with a vertical gust entering as an angle-of-attack disturbance.

    The aerodynamic and propulsive coefficients (7)-(11) are evaluated at the air-relative angle
    of attack ``alpha + alpha_w`` (``alpha_w = w_g / V`` for an upward gust velocity w_g); the
    kinematics and the thrust direction keep the body angle ``alpha``. The small rotation of the
    force vector by alpha_w is neglected (alpha_w is below 0.5 deg for the gusts studied).

    Parameters
    ----------
    x : ndarray (11,)
        Plant state, see :data:`STATE_NAMES`.
    phi, delta_e : float
        Fuel equivalence ratio and elevator deflection (rad).
    alpha_w : float
        Gust angle of attack, rad (0 for still air).
    p : ndarray
        Flat parameter array, possibly perturbed.
    dx : ndarray (11,)
        Output.
    """
    V = x[0]
    gamma = x[2]
    alpha = x[3]
    q = x[4]
    delta_c = p[I_K_EC] * delta_e
    T, D, L, M, N1, N2, N3 = forces_and_moments(V, x[1], alpha + alpha_w, phi, delta_e, delta_c,
                                                x[5], x[7], x[9], p)
    m = p[I_M]
    g = p[I_G]
    sa = math.sin(alpha)
    ca = math.cos(alpha)
    gammadot = (L + T * sa) / (m * V) - g * math.cos(gamma) / V                    # (3)
    dx[0] = (T * ca - D) / m - g * math.sin(gamma)                                 # (1)
    dx[1] = V * math.sin(gamma)                                                    # (2)
    dx[2] = gammadot
    dx[3] = q - gammadot                                                           # (4)
    dx[4] = M / p[I_IYY]                                                           # (5)
    # (6), with omega_i^2 (the paper prints omega_i)
    w = p[I_OMEGA]
    z = p[I_ZETA]
    dx[5] = x[6]
    dx[6] = -2.0 * z * w * x[6] - w * w * x[5] + N1
    w = p[I_OMEGA + 1]
    z = p[I_ZETA + 1]
    dx[7] = x[8]
    dx[8] = -2.0 * z * w * x[8] - w * w * x[7] + N2
    w = p[I_OMEGA + 2]
    z = p[I_ZETA + 2]
    dx[9] = x[10]
    dx[10] = -2.0 * z * w * x[10] - w * w * x[9] + N3


def plant_derivatives(t, x, u, params):
    """State derivative of the open-loop plant, python-control argument order ``(t, x, u, params)``.

    Parameters
    ----------
    t : float
        Time (unused: the plant is time invariant).
    x : array_like (11,)
        Plant state, see :data:`STATE_NAMES`.
    u : array_like (2,)
        Inputs ``[phi, delta_e]``.
    params : VehicleParameters or ndarray
        Parameter set or its flat array.

    Returns
    -------
    ndarray (11,)
    """
    p = params.to_array() if hasattr(params, "to_array") else np.asarray(params, dtype=float)
    dx = np.empty(N_STATES)
    plant_rhs(np.asarray(x, dtype=float), float(u[0]), float(u[1]), p, dx)
    return dx
