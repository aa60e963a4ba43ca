"""Gain-scheduled LQR with integral action on V and h: the linear baseline ``lqr-scheduled``.

What a practitioner would fly against the paper's design (ours, not the paper's; docs/compare.md).
At every point ``(V_i, h_j)`` of a grid the nominal model is trimmed in level flight
(:func:`fahv.vehicle.trim.trim_level`) and linearised (:func:`fahv.vehicle.linearise.linearise`);
its rigid part (V, h, gamma, alpha, q; the bending modes are left out of the design) is augmented
with the integrals of the V and h errors,

    d/dt [dx; z] = [A_r 0; C_I 0] [dx; z] + [B_r; 0] du,   z = [int e_V, int e_h],

and python-control's ``lqr`` gives the gain ``K_ij`` minimising
``int (x_a^T Q x_a + du^T R du) dt`` (weights ``Q = diag(q)``, ``R = diag(r)`` by Bryson's rule,
:class:`LQRWeights`). In flight the gains, the trim inputs and the trim angle of attack are
interpolated bilinearly in the measured V and h (clamped to the grid) and

    u = u_trim(V, h) + du_ff - K(V, h) [V - V_d, h - h_d, gamma_hat - gamma_d,
                                         alpha_hat - alpha_trim(V, h) - dalpha_ff, q, int e_V, int e_h],

with ``gamma_d = hdot_d / V_d``. The feedforward ``(dalpha_ff, du_ff)`` (optional,
``estimator.feedforward``) is the quasi-steady solution of the same linear model along the
reference: with ``dV = dh = dq = 0`` and ``dgamma = gamma_d`` it solves

    A_{k,gamma} gamma_d + A_{k,alpha} dalpha_ff + B_k du_ff = (Vdot_d, gammadot_d, 0)_k,  k = V, gamma, q

(``gammadot_d = d/dt (hdot_d / V_d)``), so the integrators do not have to build up the thrust and
angle of attack an accelerating climb needs.

The controller measures only V, h and q. It estimates the flight-path angle from an altitude-rate
differentiator, ``gamma_hat = hdot_f / V`` (hdot_f from the second-order filter on h), and the
angle of attack from the pitch attitude integrated from q, ``alpha_hat = theta_0 + int q dt -
gamma_hat`` (``theta_0`` the nominal level trim at the measured V and h at t = 0). An integrator
stops while the input it mainly drives is at a position limit (conditional integration: int e_V
with phi, int e_h with the elevator), so the integrators do not wind up.

The gains are computed when the block is built and cached per (settings, nominal parameter set),
so a Monte Carlo study designs them once per process.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from numba import njit

from fahv.config import ConfigError, TomlConfig, check_fields, check_range, to_mapping
from fahv.control.base import ControllerArrays, ControllerBlock
from fahv.control.filters import second_order_filter
from fahv.control.presets import register_preset
from fahv.control.references import R_HD, R_HDDOT_D, R_HDOT_D, R_VD, R_VDOT_D
from fahv.vehicle.sensors import S_H, S_Q, S_V

__all__ = ["LQRGrid", "LQRWeights", "LQREstimator", "LQRSettings", "LQRDesign",
           "ScheduledLQRController", "lqr_scheduled_step", "design_scheduled_lqr", "load_lqr",
           "LQR_PRESETS", "DESIGN_STATES", "STATE_NAMES", "DIAG_NAMES"]

#: The shipped settings files of this block (``data/presets/<name>.toml``).
LQR_PRESETS = ("lqr-scheduled",)
#: The states of the design model: the rigid states and the two error integrals.
DESIGN_STATES = ("V", "h", "gamma", "alpha", "q", "int_e_V", "int_e_h")
N_DESIGN = 7
#: Controller states: the altitude differentiator, the integrated pitch rate, the error integrals.
STATE_NAMES = ("h_f", "hdot_f", "theta_int", "int_e_V", "int_e_h")
X_HF, X_HDOT_F, X_THETA, X_INT_V, X_INT_H = range(5)
#: Diagnostics: the estimates of gamma and alpha and the scheduled trim (alpha, phi, delta_e).
DIAG_NAMES = ("gamma_est", "alpha_est", "alpha_0", "phi_0", "delta_e_0")
PARAMETER_NAMES = ("theta0", "hdot_omega", "hdot_zeta", "phi_min", "phi_max", "de_min", "de_max",
                   "anti_windup", "feedforward")
(P_THETA0, P_HDOT_OMEGA, P_HDOT_ZETA, P_PHI_MIN, P_PHI_MAX, P_DE_MIN, P_DE_MAX,
 P_ANTI_WINDUP, P_FEEDFORWARD) = range(9)
# columns of the trim table
T_PHI, T_DE, T_ALPHA = range(3)


def _increasing(name: str, values: tuple[float, ...], lo: float, hi: float, unit: str) -> None:
    if len(values) < 2:
        raise ConfigError(f"key '{name}' must list at least 2 points, got {list(values)}")
    for k, v in enumerate(values):
        check_range(f"{name}[{k}]", v, lo, hi, unit=unit)
    if any(b <= a for a, b in zip(values, values[1:])):
        raise ConfigError(f"key '{name}' = {list(values)} must be strictly increasing")


@dataclass(frozen=True)
class LQRGrid:
    """The (V, h) design points (level trims of the nominal model).

    The grid covers the manoeuvre library with margin: V 7346 -> 9346 ft/s, h 80000 -> 100000 ft.
    Outside it the gains of the nearest edge are used.
    """

    V: tuple[float, ...] = (7200.0, 7800.0, 8400.0, 9000.0, 9600.0)          # ft/s
    h: tuple[float, ...] = (75000.0, 82500.0, 90000.0, 97500.0, 105000.0)    # ft

    def __post_init__(self) -> None:
        check_fields(self, "grid")
        _increasing("grid.V", self.V, 1.0, 3e4, "ft/s")
        _increasing("grid.h", self.h, 0.0, 5e5, "ft")


@dataclass(frozen=True)
class LQRWeights:
    """Diagonal LQR weights by Bryson's rule, 1 / (acceptable size)^2 (ours).

    ``q`` weighs (V, h, gamma, alpha, q, int e_V, int e_h) in ft/s, ft, rad, rad, rad/s, ft, ft s;
    ``r`` weighs (phi, delta_e) (1, rad). The reasons of the sizes are in docs/compare.md.
    """

    q: tuple[float, ...] = (1.0, 1.0, 1e4, 1e4, 1e3, 1e-2, 1e-2)
    r: tuple[float, ...] = (1e2, 1e3)

    def __post_init__(self) -> None:
        check_fields(self, "weights")
        if len(self.q) != N_DESIGN:
            raise ConfigError(f"key 'weights.q' must list {N_DESIGN} weights {list(DESIGN_STATES)}"
                              f", got {len(self.q)}")
        if len(self.r) != 2:
            raise ConfigError(f"key 'weights.r' must list 2 weights [phi, delta_e], got "
                              f"{len(self.r)}")
        for k, v in enumerate(self.q):
            check_range(f"weights.q[{k}] ({DESIGN_STATES[k]})", v, 0.0, 1e12)
        for k, v in enumerate(self.r):
            check_range(f"weights.r[{k}]", v, 0.0, 1e12, lo_open=True)


@dataclass(frozen=True)
class LQREstimator:
    """How gamma and alpha are estimated from V, h and q, the anti-windup and the feedforward (ours).

    The altitude-rate differentiator gives gamma_hat = hdot_f / V; it must be well above the
    altitude loop (about 0.5 rad/s here) so its lag does not cost phase margin.
    """

    hdot_omega: float = 100.0   # rad/s; as the paper controller's differentiator, far above the loop
    hdot_zeta: float = 0.9      # well damped: no ringing in gamma_hat
    anti_windup: bool = True    # stop an integrator while its input is at a position limit
    feedforward: bool = True    # quasi-steady trim along the reference (module docstring)

    def __post_init__(self) -> None:
        check_fields(self, "estimator")
        check_range("estimator.hdot_omega", self.hdot_omega, 0.0, 1e4, lo_open=True,
                    unit="rad/s")
        check_range("estimator.hdot_zeta", self.hdot_zeta, 0.0, 10.0, lo_open=True)
        for name in ("anti_windup", "feedforward"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"key 'estimator.{name}' must be true or false, got "
                                  f"{getattr(self, name)!r}")


@dataclass(frozen=True)
class LQRSettings(TomlConfig):
    """The complete configuration of the gain-scheduled LQR (``data/presets/lqr-scheduled.toml``).

    Attributes
    ----------
    name, description : str
        Shown in reports.
    grid : LQRGrid
        Design points.
    weights : LQRWeights
        Q and R.
    estimator : LQREstimator
        gamma and alpha estimates and the anti-windup.
    """

    name: str = "lqr-scheduled"
    description: str = ""
    grid: LQRGrid = field(default_factory=LQRGrid)
    weights: LQRWeights = field(default_factory=LQRWeights)
    estimator: LQREstimator = field(default_factory=LQREstimator)

    def __post_init__(self) -> None:
        check_fields(self)


def load_lqr(spec: str | Path = "lqr-scheduled") -> LQRSettings:
    """A shipped LQR preset by name (:data:`LQR_PRESETS`) or settings from a TOML file.

    Parameters
    ----------
    spec : str or Path
        ``"lqr-scheduled"`` or a TOML file.

    Raises
    ------
    ConfigError
        For a name that is neither a preset nor a file, and for an invalid file.
    """
    if isinstance(spec, str) and spec in LQR_PRESETS:
        ref = resources.files("fahv") / "data" / "presets" / f"{spec}.toml"
        with resources.as_file(ref) as p:
            return LQRSettings.from_toml(p)
    path = Path(spec)
    if not path.is_file():
        raise ConfigError(f"LQR settings {str(spec)!r} are neither a preset {list(LQR_PRESETS)} "
                          "nor a file")
    return LQRSettings.from_toml(path)


@dataclass(frozen=True, eq=False)
class LQRDesign:
    """The gains of every grid point.

    Attributes
    ----------
    V, h : ndarray
        Grid points, ft/s and ft.
    K : ndarray (nV, nh, 2, 7)
        Gains on :data:`DESIGN_STATES`.
    trim : ndarray (nV, nh, 3)
        Trim ``phi``, ``delta_e`` (rad), ``alpha`` (rad) at each point.
    A, B : ndarray (nV, nh, 7, 7), (nV, nh, 7, 2)
        The augmented design models.
    poles : ndarray (nV, nh, 7), complex
        Closed-loop eigenvalues of ``A - B K`` at each point (1/s).
    ff : ndarray (nV, nh, 3, 4)
        Feedforward: ``(dalpha_ff, dphi_ff, ddelta_e_ff) = ff[..., :3] @ (Vdot_d, gammadot_d, 0)
        + ff[..., 3] gamma_d`` (module docstring).
    """

    V: np.ndarray
    h: np.ndarray
    K: np.ndarray
    trim: np.ndarray
    ff: np.ndarray
    A: np.ndarray
    B: np.ndarray
    poles: np.ndarray


def feedforward_table(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The quasi-steady feedforward of one design point (module docstring), a (3, 4) table.

    Parameters
    ----------
    A, B : ndarray (11, 11), (11, 2)
        Jacobians at the trim.

    Returns
    -------
    ndarray (3, 4)
        ``[M^-1, -M^-1 g]`` with ``M`` the (V, gamma, q) rows of the (alpha, phi, delta_e)
        columns and ``g`` their gamma column.
    """
    rows = (0, 2, 4)
    M = np.array([[A[k, 3], B[k, 0], B[k, 1]] for k in rows])
    g = np.array([A[k, 2] for k in rows])
    Minv = np.linalg.inv(M)
    return np.hstack([Minv, -(Minv @ g)[:, None]])


def augmented_model(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The design model: the rigid block of the 11-state linearisation plus the V, h integrals.

    Parameters
    ----------
    A, B : ndarray (11, 11), (11, 2)
        Jacobians of (1)-(6) at a trim (:func:`fahv.vehicle.linearise.linearise`).

    Returns
    -------
    Aa, Ba : ndarray (7, 7), (7, 2)
    """
    Aa = np.zeros((N_DESIGN, N_DESIGN))
    Aa[:5, :5] = A[:5, :5]
    Aa[5, 0] = 1.0    # d/dt int e_V = e_V
    Aa[6, 1] = 1.0    # d/dt int e_h = e_h
    Ba = np.vstack([B[:5, :], np.zeros((2, 2))])
    return Aa, Ba


_DESIGNS: dict = {}


def design_scheduled_lqr(settings: LQRSettings, vehicle) -> LQRDesign:
    """Trim, linearise and design the LQR gain at every grid point (cached per process).

    Parameters
    ----------
    settings : LQRSettings
        Grid and weights.
    vehicle : VehicleParameters
        The nominal parameter set.

    Returns
    -------
    LQRDesign

    Raises
    ------
    ConfigError
        When a grid point has no level trim, or the design there does not stabilise the model.
    """
    import control

    from fahv.vehicle.linearise import trim_and_linearise
    from fahv.vehicle.trim import TrimError

    key = (settings.grid, settings.weights, vehicle.to_array().tobytes())
    if key in _DESIGNS:
        return _DESIGNS[key]
    Vg = np.array(settings.grid.V, dtype=float)
    hg = np.array(settings.grid.h, dtype=float)
    nV, nh = Vg.size, hg.size
    K = np.zeros((nV, nh, 2, N_DESIGN))
    trim = np.zeros((nV, nh, 3))
    As = np.zeros((nV, nh, N_DESIGN, N_DESIGN))
    Bs = np.zeros((nV, nh, N_DESIGN, 2))
    poles = np.zeros((nV, nh, N_DESIGN), dtype=complex)
    ff = np.zeros((nV, nh, 3, 4))
    Q = np.diag(settings.weights.q)
    R = np.diag(settings.weights.r)
    for i, V in enumerate(Vg):
        for j, h in enumerate(hg):
            try:
                tr, A, B = trim_and_linearise(vehicle, float(V), float(h))
            except TrimError as exc:
                raise ConfigError(f"LQR grid point V = {V:g} ft/s, h = {h:g} ft: no level trim "
                                  f"of the nominal model ({exc}); change grid.V or grid.h") \
                    from None
            Aa, Ba = augmented_model(A, B)
            Kij, _, E = control.lqr(Aa, Ba, Q, R)
            if not np.all(np.real(E) < 0):
                raise ConfigError(f"LQR grid point V = {V:g} ft/s, h = {h:g} ft: the design does "
                                  f"not stabilise the model (poles {E})")
            K[i, j] = np.asarray(Kij)
            trim[i, j] = (tr.phi, tr.delta_e, tr.alpha)
            As[i, j], Bs[i, j], poles[i, j] = Aa, Ba, E
            ff[i, j] = feedforward_table(A, B)
    design = LQRDesign(V=Vg, h=hg, K=K, trim=trim, A=As, B=Bs, poles=poles, ff=ff)
    for a in (Vg, hg, K, trim, ff):
        a.setflags(write=False)
    _DESIGNS[key] = design
    return design


@njit(cache=True, inline="always")
def _locate(g, x):
    """Cell ``i`` of the increasing grid ``g`` holding ``x`` (clamped) and the weight of g[i+1]."""
    n = g.shape[0]
    if x <= g[0]:
        return 0, 0.0
    if x >= g[n - 1]:
        return n - 2, 1.0
    i = 0
    while g[i + 1] < x:
        i += 1
    return i, (x - g[i]) / (g[i + 1] - g[i])


@njit(cache=True)
def lqr_scheduled_step(t, xc, y, r, pc, data, work, u, dxc, diag):
    """The kernel (contract of :mod:`fahv.control.base`): scheduled gains and trim, the law above.

    ``work[0:7]`` holds the design-state errors.
    """
    Vg, hg, K, tr, ff = data
    V = y[S_V]
    h = y[S_H]
    q = y[S_Q]
    i, a = _locate(Vg, V)
    j, b = _locate(hg, h)
    w00 = (1.0 - a) * (1.0 - b)
    w10 = a * (1.0 - b)
    w01 = (1.0 - a) * b
    w11 = a * b
    phi_t = w00 * tr[i, j, T_PHI] + w10 * tr[i + 1, j, T_PHI] + w01 * tr[i, j + 1, T_PHI] \
        + w11 * tr[i + 1, j + 1, T_PHI]
    de_t = w00 * tr[i, j, T_DE] + w10 * tr[i + 1, j, T_DE] + w01 * tr[i, j + 1, T_DE] \
        + w11 * tr[i + 1, j + 1, T_DE]
    alpha_t = w00 * tr[i, j, T_ALPHA] + w10 * tr[i + 1, j, T_ALPHA] \
        + w01 * tr[i, j + 1, T_ALPHA] + w11 * tr[i + 1, j + 1, T_ALPHA]
    gamma_hat = xc[X_HDOT_F] / V
    alpha_hat = pc[P_THETA0] + xc[X_THETA] - gamma_hat
    V_d = r[R_VD]
    gamma_d = r[R_HDOT_D] / V_d
    # quasi-steady trim along the reference: (dalpha, dphi, ddelta_e)
    z0 = 0.0
    z1 = 0.0
    z2 = 0.0
    if pc[P_FEEDFORWARD] > 0.5:
        gammadot_d = (r[R_HDDOT_D] - gamma_d * r[R_VDOT_D]) / V_d
        for k in range(3):
            zk = 0.0
            for c, v in ((0, r[R_VDOT_D]), (1, gammadot_d), (3, gamma_d)):
                zk += v * (w00 * ff[i, j, k, c] + w10 * ff[i + 1, j, k, c]
                           + w01 * ff[i, j + 1, k, c] + w11 * ff[i + 1, j + 1, k, c])
            if k == 0:
                z0 = zk
            elif k == 1:
                z1 = zk
            else:
                z2 = zk
    e_V = V - V_d
    e_h = h - r[R_HD]
    dx = work[0:7]
    dx[0] = e_V
    dx[1] = e_h
    dx[2] = gamma_hat - gamma_d
    dx[3] = alpha_hat - alpha_t - z0
    dx[4] = q
    dx[5] = xc[X_INT_V]
    dx[6] = xc[X_INT_H]
    phi = phi_t + z1
    de = de_t + z2
    for k in range(7):
        kk = w00 * K[i, j, 0, k] + w10 * K[i + 1, j, 0, k] + w01 * K[i, j + 1, 0, k] \
            + w11 * K[i + 1, j + 1, 0, k]
        phi -= kk * dx[k]
        kk = w00 * K[i, j, 1, k] + w10 * K[i + 1, j, 1, k] + w01 * K[i, j + 1, 1, k] \
            + w11 * K[i + 1, j + 1, 1, k]
        de -= kk * dx[k]
    u[0] = phi
    u[1] = de
    dxc[X_HF], dxc[X_HDOT_F] = second_order_filter(xc[X_HF], xc[X_HDOT_F], h, pc[P_HDOT_OMEGA],
                                                   pc[P_HDOT_ZETA])
    dxc[X_THETA] = q
    dxc[X_INT_V] = e_V
    dxc[X_INT_H] = e_h
    if pc[P_ANTI_WINDUP] > 0.5:
        # conditional integration: hold an integral while the input it mainly drives is beyond
        # its position limit (int e_V: phi, int e_h: the elevator)
        if (phi > pc[P_PHI_MAX] or phi < pc[P_PHI_MIN]):
            dxc[X_INT_V] = 0.0
        if (de > pc[P_DE_MAX] or de < pc[P_DE_MIN]):
            dxc[X_INT_H] = 0.0
    if diag.shape[0] > 0:
        diag[0] = gamma_hat
        diag[1] = alpha_hat
        diag[2] = alpha_t
        diag[3] = phi_t
        diag[4] = de_t


class ScheduledLQRController(ControllerBlock):
    """Gain-scheduled LQR with integral action on V and h, from V, h and q (module docstring).

    Parameters
    ----------
    settings : LQRSettings
        Grid, weights and estimator (``load_lqr("lqr-scheduled")`` for the shipped preset).
    """

    kernel = lqr_scheduled_step
    state_names = STATE_NAMES
    diag_names = DIAG_NAMES
    estimates: dict = {}

    def __init__(self, settings: LQRSettings) -> None:
        if not isinstance(settings, LQRSettings):
            raise ConfigError(f"settings must be LQRSettings, got {type(settings).__name__}")
        self.settings = settings
        self.name = settings.name

    def design(self, vehicle) -> LQRDesign:
        """The gains on the grid (cached; :func:`design_scheduled_lqr`).

        Parameters
        ----------
        vehicle : VehicleParameters
            The nominal parameter set.
        """
        return design_scheduled_lqr(self.settings, vehicle)

    def build(self, vehicle, scenario, envelope, y0, r0, u0) -> ControllerArrays:
        """Design (or take from the cache) the gains; start the differentiator at (h0, 0), the
        attitude integral and the error integrals at 0, theta_0 at the nominal level trim."""
        from fahv.control.fuzzy_backstepping import controller_limits
        from fahv.vehicle.trim import trim_level

        d = self.design(vehicle)
        y0 = np.asarray(y0, float)
        theta0 = trim_level(float(y0[S_V]), float(y0[S_H]), vehicle).alpha
        de_lo, de_hi = controller_limits(envelope, vehicle.k_ec)
        e = self.settings.estimator
        values = {"theta0": theta0, "hdot_omega": e.hdot_omega, "hdot_zeta": e.hdot_zeta,
                  "phi_min": envelope.phi_act_min, "phi_max": envelope.phi_act_max,
                  "de_min": de_lo, "de_max": de_hi,
                  "anti_windup": 1.0 if e.anti_windup else 0.0,
                  "feedforward": 1.0 if e.feedforward else 0.0}
        pc = np.array([values[n] for n in PARAMETER_NAMES], dtype=float)
        x0 = np.array([y0[S_H], 0.0, 0.0, 0.0, 0.0])
        return ControllerArrays(params=pc, data=(d.V, d.h, d.K, d.trim, d.ff), x0=x0, n_work=N_DESIGN)

    def eigenvalues(self) -> list[complex]:
        """Poles of the altitude differentiator (the step-size check)."""
        e = self.settings.estimator
        w, z = e.hdot_omega, e.hdot_zeta
        return [complex(v) for v in np.roots([1.0, 2.0 * z * w, w * w])]

    def describe(self) -> dict:
        """The settings as plain data, marked as ours."""
        d = to_mapping(self.settings)
        d["controller"] = "gain-scheduled LQR (ours, a baseline; not the paper's)"
        return d


register_preset("lqr-scheduled", lambda: ScheduledLQRController(load_lqr("lqr-scheduled")))
