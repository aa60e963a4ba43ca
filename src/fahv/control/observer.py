"""Reduced-order fuzzy observer (27)-(28) as a compiled kernel (docs/controller.md, Observer)."""

from __future__ import annotations

from numba import njit

__all__ = ["observer_derivatives"]


@njit(cache=True)
def observer_derivatives(gamma_hat, alpha_hat, V, hdot, q, F_hat_gamma, F_hat_alpha, g_gamma, k_o):
    """(gamma_hat', alpha_hat') of the reduced-order observer, equations (27)-(28).

    gamma_hat' = F_hat_gamma + g_gamma alpha_hat + k_o (hdot/V - gamma_hat)   (27; the paper prints k_alpha)
    alpha_hat' = F_hat_alpha - g_gamma alpha_hat + q                        (28; g_alpha = 1)

    alpha_hat has no output injection: its error decays at the rate g_gamma only.
    """
    gamma_hat_dot = F_hat_gamma + g_gamma * alpha_hat + k_o * (hdot / V - gamma_hat)
    alpha_hat_dot = F_hat_alpha - g_gamma * alpha_hat + q
    return gamma_hat_dot, alpha_hat_dot
