"""Sigma-modified adaptive laws (37), (39), (41), (43) as a compiled kernel (docs/controller.md)."""

from __future__ import annotations

import math

from numba import njit

__all__ = ["adaptive_law", "weight_norm"]


@njit(cache=True)
def adaptive_law(theta, phi, e, beta, sigma, theta_prior, dtheta):
    """theta_k' = beta_k e_k phi_k(x_k) - sigma_k (theta_k - theta0_k), written into ``dtheta``.

    Equations (37) (k = gamma), (39) (alpha), (41) (q) and (43) (V); ``theta_prior`` is the
    paper's theta'_k (a constant for every rule).
    """
    be = beta * e
    for i in range(theta.shape[0]):
        dtheta[i] = be * phi[i] - sigma * (theta[i] - theta_prior)


@njit(cache=True, inline="always")
def weight_norm(v):
    """Euclidean norm of a weight vector (the ||theta_k|| diagnostics of the controllers)."""
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i] * v[i]
    return math.sqrt(s)
