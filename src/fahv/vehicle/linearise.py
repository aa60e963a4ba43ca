"""Linearisation of the FAHV equations of motion and the open-loop poles.

The Jacobians ``A = df/dx`` and ``B = df/du`` of ``xdot = f(x, u)`` (equations (1)-(6), inputs
``u = [phi, delta_e]``) are computed by central differences of the compiled kernel
:func:`fahv.vehicle.eom.plant_rhs` (a complex step is not available through numba). Step ``j`` is
``eps * max(|z_j|, s_j)``, with ``z`` the stacked ``[x, u]`` and ``s_j`` a typical magnitude of
that variable (:data:`TYPICAL_MAGNITUDES`), so that every step is small relative to the variable
and still large against rounding. The default ``eps`` is ``(machine epsilon)^(1/3)``, the optimum
for a central difference; the truncation error is then about 1e-10 relative. A test checks the
result against a complex-step derivative of an independent implementation of the equations and
against python-control's ``linearize``.
"""

from __future__ import annotations

import numpy as np

from fahv.vehicle.eom import N_STATES, plant_rhs
from fahv.vehicle.parameters import VehicleParameters

__all__ = ["linearise", "open_loop_poles", "trim_and_linearise", "TYPICAL_MAGNITUDES",
           "DEFAULT_EPS"]

#: Relative step of the central differences (cube root of machine epsilon).
DEFAULT_EPS = float(np.finfo(float).eps ** (1.0 / 3.0))

#: Typical magnitude of each state and input, the floor of the step scale (ft/s, ft, rad, rad,
#: rad/s, modal coordinates and rates, then phi and delta_e in rad).
TYPICAL_MAGNITUDES = np.array([
    1000.0,   # V, ft/s
    1000.0,   # h, ft
    0.1,      # gamma, rad
    0.1,      # alpha, rad
    0.1,      # q, rad/s
    1.0,      # eta1
    10.0,     # eta1dot
    1.0,      # eta2
    10.0,     # eta2dot
    1.0,      # eta3
    10.0,     # eta3dot
    0.1,      # phi
    0.1,      # delta_e, rad
])


def _as_array(params) -> np.ndarray:
    if isinstance(params, VehicleParameters):
        return params.to_array()
    return np.asarray(params, dtype=float)


def linearise(x, u, params, *, eps=None) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``A = df/dx`` (11 x 11) and ``B = df/du`` (11 x 2) at any state and input.

    Parameters
    ----------
    x : array_like (11,)
        State (see :data:`fahv.vehicle.eom.STATE_NAMES`).
    u : array_like (2,)
        Inputs ``[phi, delta_e]``.
    params : VehicleParameters or ndarray
        Parameter set or its flat array.
    eps : float or array_like (13,), optional
        A float: the relative step (default :data:`DEFAULT_EPS`), step ``j`` being
        ``eps * max(|z_j|, TYPICAL_MAGNITUDES[j])``. An array of 13: the absolute steps for
        ``[x, u]``.

    Returns
    -------
    A : ndarray (11, 11)
    B : ndarray (11, 2)
    """
    p = _as_array(params)
    x = np.asarray(x, dtype=float).reshape(-1)
    u = np.asarray(u, dtype=float).reshape(-1)
    if x.shape != (N_STATES,) or u.shape != (2,):
        raise ValueError(f"x must have {N_STATES} entries and u 2, got {x.shape} and {u.shape}")
    z = np.concatenate([x, u])
    if eps is None or np.ndim(eps) == 0:
        rel = DEFAULT_EPS if eps is None else float(eps)
        steps = rel * np.maximum(np.abs(z), TYPICAL_MAGNITUDES)
    else:
        steps = np.asarray(eps, dtype=float).reshape(-1)
        if steps.shape != z.shape:
            raise ValueError(f"eps must be a number or {z.size} steps, got shape {steps.shape}")
    J = np.empty((N_STATES, z.size))
    fp = np.empty(N_STATES)
    fm = np.empty(N_STATES)
    for j in range(z.size):
        zp = z.copy()
        zm = z.copy()
        zp[j] += steps[j]
        zm[j] -= steps[j]
        plant_rhs(zp[:N_STATES], zp[N_STATES], zp[N_STATES + 1], p, fp)
        plant_rhs(zm[:N_STATES], zm[N_STATES], zm[N_STATES + 1], p, fm)
        J[:, j] = (fp - fm) / (zp[j] - zm[j])   # the steps actually taken (exact in floating point)
    return J[:, :N_STATES].copy(), J[:, N_STATES:].copy()


def _sort_poles(poles: np.ndarray) -> np.ndarray:
    """Sort by decreasing real part, then by imaginary part (conjugates adjacent)."""
    poles = np.asarray(poles, dtype=complex)
    order = np.lexsort((np.round(poles.imag, 12), -np.round(poles.real, 12)))
    return poles[order]


def trim_and_linearise(params, V: float, h: float, *, gamma: float = 0.0, eps=None):
    """Trim (:func:`fahv.vehicle.trim.trim_level`) and linearise there: returns ``(trim, A, B)``."""
    from fahv.vehicle.trim import trim_level

    tr = trim_level(V, h, params, gamma=gamma)
    A, B = linearise(tr.x, tr.u, params, eps=eps)
    return tr, A, B


def open_loop_poles(params, V: float, h: float, *, gamma: float = 0.0) -> np.ndarray:
    """Open-loop poles at the trim: eigenvalues of ``A``, sorted by decreasing real part.

    Raises :class:`fahv.vehicle.trim.TrimError` if there is no trim at ``(V, h)``.
    """
    _, A, _ = trim_and_linearise(params, V, h, gamma=gamma)
    return _sort_poles(np.linalg.eigvals(A))
