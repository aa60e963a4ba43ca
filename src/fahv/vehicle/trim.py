"""Trim of the FAHV: steady flight at a given velocity and altitude (docs/vehicle.md).

A trim is a state and input at which every derivative of (1)-(6) except ``hdot`` vanishes. For
given ``V``, ``h`` and flight path angle ``gamma`` (0: level flight) the unknowns are the angle of
attack ``alpha``, the fuel equivalence ratio ``phi``, the elevator ``delta_e`` (canard ganged,
``delta_c = k_ec delta_e``) and the static modal displacements ``eta``; ``q`` and the modal rates
are zero. The static bending is eliminated exactly: with ``eta'' = eta' = 0`` equation (6) reads

    omega_i^2 eta_i = N_i(alpha, delta_e, delta_c, eta)                                   (6), (11)

which is linear in ``eta`` (a 3 x 3 solve). The remaining three equations
``Vdot = gammadot = qdot = 0`` in ``[alpha, phi, delta_e]`` are solved with
:func:`scipy.optimize.root` (scaled residuals) from a rigid-body initial guess, and the result is
verified by evaluating the compiled kernel. A trim that cannot be found, or does not pass the
verification, raises :class:`TrimError`; it never returns a
wrong answer silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import root

from fahv.vehicle.eom import N_STATES, STATE_NAMES, plant_rhs
from fahv.vehicle.forces import dynamic_pressure
from fahv.vehicle.parameters import LAYOUT, VehicleParameters

__all__ = ["TrimResult", "TrimError", "trim_level", "static_bending", "trim_residuals",
           "RESIDUAL_RTOL", "ALPHA_LIMIT", "DELTA_LIMIT"]

#: Tolerance of the verification: every scaled derivative (see :func:`trim_residuals`) below this.
RESIDUAL_RTOL = 1e-8
#: A solution beyond these is rejected as non-physical (the curve fit means nothing there), as is
#: a negative fuel equivalence ratio.
ALPHA_LIMIT = 0.5             # rad (28.6 deg)
DELTA_LIMIT = 0.5 * math.pi   # rad


class TrimError(RuntimeError):
    """No trim could be found (or the one found does not satisfy the equations of motion)."""


@dataclass(frozen=True, eq=False)
class TrimResult:
    """A trimmed flight condition.

    Attributes
    ----------
    alpha : float
        Angle of attack, rad.
    phi : float
        Fuel equivalence ratio.
    delta_e : float
        Elevator deflection, rad.
    delta_c : float
        Canard deflection ``k_ec delta_e``, rad.
    eta : ndarray (3,)
        Static modal displacements ``[eta1, eta2, eta3]``.
    x : ndarray (11,)
        Full state (see :data:`fahv.vehicle.eom.STATE_NAMES`); ``q`` and the modal rates are zero.
    u : ndarray (2,)
        Inputs ``[phi, delta_e]``.
    V, h, gamma : float
        The requested velocity (ft/s), altitude (ft) and flight path angle (rad).
    residual : float
        Max abs of the state derivative at the trim, ``hdot`` excluded (raw units).
    scaled_residual : float
        Max abs of the scaled derivatives of :func:`trim_residuals` (dimensionless).
    success : bool
        True when ``scaled_residual < RESIDUAL_RTOL`` (always true for a returned result).
    """

    alpha: float
    phi: float
    delta_e: float
    delta_c: float
    eta: np.ndarray
    x: np.ndarray
    u: np.ndarray
    V: float
    h: float
    residual: float
    success: bool
    gamma: float = 0.0
    scaled_residual: float = 0.0
    nfev: int = field(default=0, compare=False)

    def as_dict(self) -> dict:
        """Plain dictionary for JSON reports."""
        return {
            "V": self.V, "h": self.h, "gamma": self.gamma,
            "alpha": self.alpha, "alpha_deg": math.degrees(self.alpha),
            "phi": self.phi,
            "delta_e": self.delta_e, "delta_e_deg": math.degrees(self.delta_e),
            "delta_c": self.delta_c, "delta_c_deg": math.degrees(self.delta_c),
            "eta": [float(v) for v in self.eta],
            "x": [float(v) for v in self.x], "u": [float(v) for v in self.u],
            "residual": self.residual, "scaled_residual": self.scaled_residual,
            "success": self.success,
        }


def _as_array(params) -> np.ndarray:
    if isinstance(params, VehicleParameters):
        return params.to_array()
    return np.asarray(params, dtype=float)


def static_bending(V: float, h: float, alpha: float, delta_e: float, params) -> np.ndarray:
    """Static modal displacements: solve ``omega_i^2 eta_i = N_i(alpha, delta_e, delta_c, eta)``.

    Equations (6) and (11) with ``eta'' = eta' = 0``:
    ``(diag(omega^2) - qbar S N_eta) eta
    = qbar S (N_a2 alpha^2 + N_a alpha + N_de delta_e + N_dc delta_c + N_0)``, with the ganged
    canard ``delta_c = k_ec delta_e``.

    Raises
    ------
    TrimError
        If the static aeroelastic system is singular (divergence dynamic pressure).
    """
    p = _as_array(params)
    qS = dynamic_pressure(float(V), float(h), p) * p[LAYOUT["S"]][0]
    delta_c = p[LAYOUT["k_ec"]][0] * delta_e
    omega = p[LAYOUT["omega"]]
    n_eta = p[LAYOUT["N_eta"]].reshape(3, 3)
    rhs = qS * (p[LAYOUT["N_a2"]] * alpha * alpha + p[LAYOUT["N_a"]] * alpha
                + p[LAYOUT["N_de"]] * delta_e + p[LAYOUT["N_dc"]] * delta_c + p[LAYOUT["N_0"]])
    K = np.diag(omega**2) - qS * n_eta
    if not np.all(np.isfinite(K)) or np.linalg.cond(K) > 1e12:
        raise TrimError(
            f"static bending at V = {V} ft/s, h = {h} ft is singular (omega^2 - qbar S N_eta has "
            f"condition number {np.linalg.cond(K):.3g}): aeroelastic divergence")
    return np.linalg.solve(K, rhs)


def _residual_scales(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Characteristic magnitudes of each derivative, for a dimensionless trim residual."""
    V, h = x[0], x[1]
    g = p[LAYOUT["g"]][0]
    qS = dynamic_pressure(V, h, p) * p[LAYOUT["S"]][0]
    omega = p[LAYOUT["omega"]]
    s = np.empty(N_STATES)
    s[0] = g                                   # Vdot, ft/s^2
    s[1] = 1.0                                 # hdot (not a trim condition)
    s[2] = s[3] = g / abs(V)                   # gammadot, alphadot, rad/s
    s[4] = qS * p[LAYOUT["cbar"]][0] / p[LAYOUT["Iyy"]][0]   # qdot: aerodynamic pitch acceleration
    for i in range(3):
        w2 = omega[i] ** 2
        s[5 + 2 * i] = omega[i]                # eta_i dot (zero at trim by construction)
        s[6 + 2 * i] = w2 * max(1.0, abs(x[5 + 2 * i]))   # eta_i ddot
    return s


def trim_residuals(x, u, params) -> np.ndarray:
    """Scaled state derivative at ``(x, u)``: each entry divided by its characteristic magnitude.

    ``Vdot / g``, ``gammadot V / g``, ``alphadot V / g``, ``qdot / (qbar S cbar / Iyy)``,
    ``eta_i' / omega_i`` and ``eta_i'' / (omega_i^2 max(1, |eta_i|))``. The ``hdot`` entry is set
    to 0 (in a trimmed climb it is the climb rate, not a residual).
    """
    p = _as_array(params)
    x = np.asarray(x, dtype=float)
    dx = np.empty(N_STATES)
    plant_rhs(x, float(u[0]), float(u[1]), p, dx)
    r = dx / _residual_scales(x, p)
    r[1] = 0.0
    return r


def _initial_guess(V: float, h: float, gamma: float, p: np.ndarray) -> np.ndarray:
    """Rigid-body, small-angle guess: lift balances weight, thrust balances drag, CM = 0."""
    qS = dynamic_pressure(V, h, p) * p[LAYOUT["S"]][0]
    m, g = p[LAYOUT["m"]][0], p[LAYOUT["g"]][0]
    k_ec = p[LAYOUT["k_ec"]][0]
    cl_a = p[LAYOUT["CL_a"]][0]
    alpha = (m * g * math.cos(gamma) / qS - p[LAYOUT["CL_0"]][0]) / cl_a if cl_a != 0 else 0.02
    alpha = float(np.clip(alpha, -0.08, 0.17))
    cm_d = p[LAYOUT["CM_de"]][0] + k_ec * p[LAYOUT["CM_dc"]][0]
    cm0 = p[LAYOUT["CM_a2"]][0] * alpha**2 + p[LAYOUT["CM_a"]][0] * alpha + p[LAYOUT["CM_0"]][0]
    delta_e = float(np.clip(-cm0 / cm_d, -0.35, 0.35)) if cm_d != 0 else 0.0
    a = alpha
    ct_phi = ((p[LAYOUT["CT_phi_a3"]][0] * a + p[LAYOUT["CT_phi_a2"]][0]) * a
              + p[LAYOUT["CT_phi_a"]][0]) * a + p[LAYOUT["CT_phi_0"]][0]
    ct = ((p[LAYOUT["CT_a3"]][0] * a + p[LAYOUT["CT_a2"]][0]) * a + p[LAYOUT["CT_a"]][0]) * a \
        + p[LAYOUT["CT_0"]][0]
    cd = p[LAYOUT["CD_a2"]][0] * a * a + p[LAYOUT["CD_a"]][0] * a + p[LAYOUT["CD_0"]][0]
    phi = (cd + m * g * math.sin(gamma) / qS - ct) / ct_phi if ct_phi != 0 else 0.2
    phi = float(np.clip(phi, 0.05, 1.2))
    return np.array([alpha, phi, delta_e])


def _state(V, h, gamma, alpha, eta) -> np.ndarray:
    x = np.zeros(N_STATES)
    x[0], x[1], x[2], x[3] = V, h, gamma, alpha
    x[5], x[7], x[9] = eta
    return x


def trim_level(V: float, h: float, params: VehicleParameters, *, gamma: float = 0.0,
               x0: np.ndarray | None = None) -> TrimResult:
    """Trim the vehicle in steady flight at velocity ``V`` and altitude ``h``.

    Parameters
    ----------
    V : float
        Velocity, ft/s (> 0).
    h : float
        Altitude, ft.
    params : VehicleParameters or ndarray
        Parameter set (the truth model, possibly perturbed) or its flat array.
    gamma : float, optional
        Flight path angle, rad (0: level flight; otherwise a steady climb at this ``gamma``;
        ``hdot`` is then ``V sin(gamma)`` and not a trim condition).
    x0 : array_like (3,), optional
        Initial guess ``[alpha, phi, delta_e]``; default a rigid-body estimate.

    Returns
    -------
    TrimResult

    Raises
    ------
    TrimError
        If the solver does not converge, or the converged point does not make every scaled
        derivative smaller than :data:`RESIDUAL_RTOL`. The message gives V, h and the residual.
    """
    V = float(V)
    h = float(h)
    gamma = float(gamma)
    if not (math.isfinite(V) and V > 0):
        raise TrimError(f"cannot trim at V = {V} ft/s: V must be a positive finite number")
    if not (math.isfinite(h) and math.isfinite(gamma)):
        raise TrimError(f"cannot trim at V = {V} ft/s, h = {h} ft, gamma = {gamma}: not finite")
    p = _as_array(params)
    k_ec = p[LAYOUT["k_ec"]][0]
    dx = np.empty(N_STATES)
    nfev = 0

    def point(z):
        alpha, phi, delta_e = z
        eta = static_bending(V, h, alpha, delta_e, p)
        return _state(V, h, gamma, alpha, eta), eta

    def fun(z):
        nonlocal nfev
        nfev += 1
        x, _ = point(z)
        plant_rhs(x, float(z[1]), float(z[2]), p, dx)
        s = _residual_scales(x, p)
        return np.array([dx[0] / s[0], dx[2] / s[2], dx[4] / s[4]])

    guesses = [np.asarray(x0, dtype=float)] if x0 is not None else []
    guesses += [_initial_guess(V, h, gamma, p), np.array([0.02, 0.2, 0.1]),
                np.array([0.0, 0.5, 0.0])]
    def physical(z) -> bool:
        return bool(z[1] >= 0.0 and abs(z[0]) < ALPHA_LIMIT and abs(z[2]) < DELTA_LIMIT)

    best = None          # (z, residual, message, key): physical solutions first, then residual
    messages = []
    for z0 in guesses:
        try:
            with np.errstate(all="ignore"):
                sol = root(fun, z0, method="hybr", options={"xtol": 1e-13, "maxfev": 400})
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:  # pragma: no cover
            messages.append(str(exc))
            continue
        if not np.all(np.isfinite(sol.x)):
            messages.append("non-finite iterate")
            continue
        r = float(np.max(np.abs(fun(sol.x))))
        key = (not physical(sol.x), r)
        if best is None or key < best[3]:
            best = (sol.x, r, sol.message, key)
        if key[0] is False and r < RESIDUAL_RTOL:
            break
    if best is None:
        raise TrimError(f"trim at V = {V} ft/s, h = {h} ft failed: {'; '.join(messages)}")
    z, _, message, _ = best
    message = " ".join(str(message).split())
    x, eta = point(z)
    alpha, phi, delta_e = (float(v) for v in z)
    u = np.array([phi, delta_e])
    # Verification with the kernel, on the full 11-state derivative.
    scaled = trim_residuals(x, u, p)
    scaled_res = float(np.max(np.abs(scaled)))
    plant_rhs(x, phi, delta_e, p, dx)
    raw = np.abs(dx)
    raw[1] = 0.0
    residual = float(np.max(raw))
    where = (f"at alpha = {alpha:.6g} rad, phi = {phi:.6g}, delta_e = {delta_e:.6g} rad")
    if not (scaled_res < RESIDUAL_RTOL):
        worst = int(np.argmax(np.abs(scaled)))
        raise TrimError(
            f"no trim found at V = {V} ft/s, h = {h} ft, gamma = {gamma} rad: residual "
            f"{residual:.3g} (scaled {scaled_res:.3g} in d{STATE_NAMES[worst]}/dt, tolerance "
            f"{RESIDUAL_RTOL:g}) {where} ({message})")
    if not physical(z):
        raise TrimError(
            f"no physical trim found at V = {V} ft/s, h = {h} ft, gamma = {gamma} rad: the "
            f"equations balance (residual {residual:.3g}) only {where}, outside phi >= 0, "
            f"|alpha| < {ALPHA_LIMIT} rad, |delta_e| < {DELTA_LIMIT:.4g} rad")
    return TrimResult(alpha=alpha, phi=phi, delta_e=delta_e, delta_c=float(k_ec * delta_e),
                      eta=np.array(eta, dtype=float), x=x, u=u, V=V, h=h, residual=residual,
                      success=True, gamma=gamma, scaled_residual=scaled_res, nfev=nfev)
