"""Backstepping virtual controls and control laws (35), (36), (38), (40), (42) as compiled kernels.

Symbols: e_h = h - h_d, e_gamma = gamma_hat - gamma_c, e_alpha = alpha_hat - alpha_c,
e_q = q - q_c, e_V = V - V_d; ``*_c`` and ``*dot_c`` are the command-filtered virtual control and
its filtered derivative; eb_k is the paper's bound eta-bar_k; F_hat_k the approximated unknown
dynamics (18).
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["gamma_virtual", "alpha_virtual", "q_virtual", "elevator_law", "velocity_law"]


@njit(cache=True)
def gamma_virtual(V, e_h, hdot_d, k_h):
    """Flight-path-angle virtual control gamma_d = (-k_h e_h + hdot_d)/V, equation (35)."""
    return (-k_h * e_h + hdot_d) / V


@njit(cache=True)
def alpha_virtual(e_gamma, e_h, V, hdot, gamma_hat, gammadot_c, F_hat_gamma, g_gamma, k_gamma,
                  k_o, eb_gamma, kappa, V_bar):
    """Angle-of-attack virtual control alpha_d, equation (36).

    alpha_d = (1/g_gamma)(-k_gamma e_gamma - F_hat_gamma - k_o (hdot/V - gamma_hat) + gammadot_c
              - eb_gamma tanh(eb_gamma e_gamma/kappa) - V e_h/V_bar^2)
    """
    return (-k_gamma * e_gamma - F_hat_gamma - k_o * (hdot / V - gamma_hat) + gammadot_c
            - eb_gamma * math.tanh(eb_gamma * e_gamma / kappa) - V * e_h / (V_bar * V_bar)) / g_gamma


@njit(cache=True)
def q_virtual(e_alpha, e_gamma, alpha_hat, alphadot_c, F_hat_alpha, g_gamma, k_alpha, eb_alpha,
              kappa):
    """Pitch-rate virtual control q_d, equation (38), with g_alpha = 1.

    q_d = -k_alpha e_alpha - F_hat_alpha + g_gamma alpha_hat + alphadot_c
          - eb_alpha tanh(eb_alpha e_alpha/kappa) - g_gamma e_gamma
    """
    return (-k_alpha * e_alpha - F_hat_alpha + g_gamma * alpha_hat + alphadot_c
            - eb_alpha * math.tanh(eb_alpha * e_alpha / kappa) - g_gamma * e_gamma)


@njit(cache=True)
def elevator_law(e_q, e_alpha, qdot_c, F_hat_q, g_q, k_q, eb_q, kappa):
    """Elevator deflection delta_e, equation (40), with g_alpha = 1.

    delta_e = (1/g_q)(-k_q e_q - F_hat_q + qdot_c - eb_q tanh(eb_q e_q/kappa) - e_alpha)
    """
    return (-k_q * e_q - F_hat_q + qdot_c - eb_q * math.tanh(eb_q * e_q / kappa) - e_alpha) / g_q


@njit(cache=True)
def velocity_law(e_V, Vdot_d, F_hat_V, g_V, k_V, eb_V, kappa):
    """Fuel equivalence ratio phi, equation (42).

    phi = (1/g_V(alpha_hat))(-k_V e_V - F_hat_V + Vdot_d - eb_V tanh(eb_V e_V/kappa))
    """
    return (-k_V * e_V - F_hat_V + Vdot_d - eb_V * math.tanh(eb_V * e_V / kappa)) / g_V
