"""Design checker for the stability theorem of Section VI of the paper (Theorem 1, (44)-(52)).

For a controller preset the checker

1. bounds g_gamma = qbar S CL_a/(m V) (the paper's g-bar and g-underbar of (33)) over the flight
   envelope and over the shipped manoeuvres (the references of every scenario in
   ``data/scenarios``, nominal model);
2. checks the theorem's gain conditions below (52):
   (a) -k_o + g-bar/(2 eps1) + 1 < 0, (b) -g-underbar + g-bar eps1/2 + (eps2 + eps3)/2 < 0,
   (c) k_i > 1/2 for i = h, gamma, alpha, (d) k_q, k_V > 0, (e) sigma_k > 0 and beta_k > 0;
   (a) and (b) hold for some eps1 exactly when g-bar/(2 (k_o - 1)) < 2 g-underbar/g-bar;
3. chooses eps1, eps2, eps3 that minimise the ultimate bound lambda/c and reports c, lambda and the
   ultimate bounds of the tracking errors, W(inf) <= lambda/c with W >= e_V^2/2 and
   W >= e_h^2/(2 V-bar^2): |e_V| <= sqrt(2 lambda/c), |e_h| <= V-bar sqrt(2 lambda/c).

Two misprints of the paper are resolved (docs/robust.md, "Design checker"): c is the decay rate of
every part of W in (44) -- c = min{2(k_o - g-bar/(2 eps1) - 1), 2(g-underbar - g-bar eps1/2 -
(eps2 + eps3)/2), 2(k_i - 1/2), 2 k_q, 2 k_V, sigma_k}, positive when the conditions hold (the
paper writes 2 max{...} of the negative coefficients and -sigma_k/(2 beta_k)); the last term of
lambda is A-bar^2/(2 eps3) (the paper's (50) prints eps2). The bounds the theorem assumes are taken
from the preset and the model: delta-bar_k of Assumption 3 are the preset's robust-term bounds
eb_k, ||theta*_k - theta'_k||^2 <= M_k (F-bar_k + |theta'_k|)^2 with F-bar_k the largest unknown
dynamics on the premise set (sampled over random30 truth models), A-bar the bound of A in (49)
over the premise set and the fuel range.

The theorem is about the paper's observer (27)-(28). For the ``robust`` preset (ours) conditions
(a) and (b) are replaced by the eigenvalues of its observer's error dynamics at the steady-state
Kalman gain over the g_gamma range and with a +-30 % lift-slope error (the observable part; the
lift residual / attitude direction is unobservable and held by the projection), and the observer
terms of c become twice its slowest observable decay rate.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from fahv.config import ConfigError

__all__ = ["Condition", "DesignCheck", "check_design", "g_gamma_bounds", "render_design_check",
           "theorem_conditions", "optimise_epsilons", "robust_observer_rates", "to_jsonable",
           "KAPPA_PRIME"]

#: e eta - e eta-bar tanh(eta-bar e/kappa) <= 0.2785 kappa (the paper's kappa').
KAPPA_PRIME = 0.2785


@dataclasses.dataclass(frozen=True)
class Condition:
    """One condition of the theorem: its name, the expression, its value and whether it holds."""

    name: str
    expression: str
    value: float
    holds: bool


@dataclasses.dataclass
class DesignCheck:
    """The checker's result for one preset (see the module docstring).

    Attributes
    ----------
    controller : str
        Preset name.
    observer : str
        ``"paper (27)-(28)"`` or ``"robust Kalman-Bucy (R2)-(R3)"``.
    g_gamma : dict
        ``{"envelope": (min, max), "manoeuvre": (min, max)}``, 1/s.
    conditions : list of Condition
    epsilons : tuple or None
        (eps1, eps2, eps3) minimising lambda/c, None when (a)-(b) cannot hold.
    c, lam : float
        Decay rate (1/s) and constant of (51); NaN when a condition fails.
    terms : dict
        The contributions to lambda and the bounds used for them.
    bounds : dict
        Ultimate bounds ``e_V`` (ft/s), ``e_h`` (ft) and ``W`` (lambda/c).
    notes : list of str
    """

    controller: str
    observer: str
    g_gamma: dict
    conditions: list
    epsilons: tuple | None
    c: float
    lam: float
    terms: dict
    bounds: dict
    notes: list

    @property
    def all_hold(self) -> bool:
        """True when every condition holds."""
        return all(c.holds for c in self.conditions)

    def as_dict(self) -> dict:
        """JSON-serialisable form."""
        d = dataclasses.asdict(self)
        d["all_hold"] = self.all_hold
        return d


# ---------------------------------------------------------------------------------------------
# Bounds of g_gamma
# ---------------------------------------------------------------------------------------------

def _g_gamma(V, h, p) -> np.ndarray:
    from fahv.vehicle.parameters import I_CL_A, I_H0, I_HS, I_M, I_RHO0, I_S

    rho = p[I_RHO0] * np.exp(-(np.asarray(h) - p[I_H0]) / p[I_HS])
    qS = 0.5 * rho * np.asarray(V) ** 2 * p[I_S]
    return qS * p[I_CL_A] / (p[I_M] * np.asarray(V))


def _reference_history(scenario, dt: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """V_d(t), h_d(t) of a scenario's prefilters (second order, from rest), by RK4."""
    x0 = scenario.initial_state
    c, f = scenario.commands, scenario.prefilters
    out_V, out_h = [], []
    for x_start, step, w, z, out in ((x0.V, c.V_step, f.V_omega, f.V_zeta, out_V),
                                     (x0.h, c.h_step, f.h_omega, f.h_zeta, out_h)):
        x, v = x_start, 0.0
        target = x_start + step

        def rhs(x, v):
            return v, w * w * (target - x) - 2.0 * z * w * v

        n = int(round(scenario.duration / dt))
        for _ in range(n + 1):
            out.append(x)
            k1 = rhs(x, v)
            k2 = rhs(x + 0.5 * dt * k1[0], v + 0.5 * dt * k1[1])
            k3 = rhs(x + 0.5 * dt * k2[0], v + 0.5 * dt * k2[1])
            k4 = rhs(x + dt * k3[0], v + dt * k3[1])
            x += dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return np.array(out_V), np.array(out_h)


def g_gamma_bounds(vehicle=None, envelope=None, scenarios=None) -> dict:
    """g_gamma = qbar S CL_a/(m V) bounded over the envelope and over the manoeuvres, 1/s.

    Parameters
    ----------
    vehicle : VehicleParameters, optional
        Nominal set (default: the shipped one).
    envelope : Envelope, optional
        Flight envelope (default: :class:`fahv.vehicle.envelope.Envelope`).
    scenarios : sequence of Scenario or names, optional
        Manoeuvres (default: every shipped scenario).

    Returns
    -------
    dict
        ``{"envelope": (min, max), "manoeuvre": (min, max), "scenarios": [names]}``.
    """
    from fahv.sim.scenario import load_scenario
    from fahv.vehicle.envelope import Envelope
    from fahv.vehicle.parameters import default_parameters

    p = (vehicle or default_parameters()).to_array()
    env = envelope or Envelope()
    V = np.linspace(env.V_min, env.V_max, 41)
    h = np.linspace(env.h_min, env.h_max, 41)
    VV, HH = np.meshgrid(V, h)
    g_env = _g_gamma(VV, HH, p)
    if scenarios is None:
        scenarios = _shipped_scenarios()
    g_min, g_max, names = math.inf, -math.inf, []
    for sc in scenarios:
        sc = load_scenario(sc) if isinstance(sc, str) else sc
        Vd, hd = _reference_history(sc)
        g = _g_gamma(Vd, hd, p)
        g_min, g_max = min(g_min, float(g.min())), max(g_max, float(g.max()))
        names.append(sc.name)
    return {"envelope": (float(g_env.min()), float(g_env.max())), "manoeuvre": (g_min, g_max),
            "scenarios": names}


def _shipped_scenarios() -> list[str]:
    from importlib import resources

    folder = resources.files("fahv") / "data" / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


# ---------------------------------------------------------------------------------------------
# The theorem's conditions, epsilons, c and lambda
# ---------------------------------------------------------------------------------------------

def theorem_conditions(k_o: float, g_lo: float, g_hi: float, eps: tuple[float, float, float],
                       gains: dict, sigma: dict, beta: dict) -> list[Condition]:
    """The conditions below (52) for given eps = (eps1, eps2, eps3).

    Parameters
    ----------
    k_o : float
        Observer gain of (27), 1/s (NaN: the observer conditions are not the theorem's).
    g_lo, g_hi : float
        g-underbar and g-bar, 1/s.
    eps : (float, float, float)
        Young's-inequality parameters.
    gains : dict
        ``k_h, k_gamma, k_alpha, k_q, k_V``, 1/s.
    sigma, beta : dict
        sigma_k (1/s) and beta_k per channel ``V, gamma, alpha, q``.

    Returns
    -------
    list of Condition
    """
    e1, e2, e3 = eps
    out = []
    if math.isfinite(k_o):
        a = -k_o + g_hi / (2.0 * e1) + 1.0
        b = -g_lo + g_hi * e1 / 2.0 + (e2 + e3) / 2.0
        out.append(Condition("(a) observer gamma", "-k_o + g_max/(2 eps1) + 1 < 0", a, a < 0.0))
        out.append(Condition("(b) observer alpha", "-g_min + g_max eps1/2 + (eps2+eps3)/2 < 0",
                             b, b < 0.0))
    for k in ("k_h", "k_gamma", "k_alpha"):
        out.append(Condition(f"(c) {k}", f"{k} > 1/2", gains[k], gains[k] > 0.5))
    for k in ("k_q", "k_V"):
        out.append(Condition(f"(d) {k}", f"{k} > 0", gains[k], gains[k] > 0.0))
    for ch in sigma:
        out.append(Condition(f"(e) sigma_{ch}", f"sigma_{ch} > 0", sigma[ch], sigma[ch] > 0.0))
        out.append(Condition(f"(e) beta_{ch}", f"beta_{ch} > 0", beta[ch], beta[ch] > 0.0))
    return out


def _rate_and_lambda(eps, view, g_lo, g_hi):
    """(c, lambda, terms) of (51)-(52) for eps (NaN c when a rate is not positive)."""
    e1, e2, e3 = eps
    g = view["gains"]
    rates = [2.0 * (g["k_h"] - 0.5), 2.0 * (g["k_gamma"] - 0.5), 2.0 * (g["k_alpha"] - 0.5),
             2.0 * g["k_q"], 2.0 * g["k_V"]]
    if math.isfinite(view["k_o"]):
        rates += [2.0 * (view["k_o"] - g_hi / (2.0 * e1) - 1.0),
                  2.0 * (g_lo - g_hi * e1 / 2.0 - (e2 + e3) / 2.0)]
    else:   # the robust observer's decay, less the Young terms of delta_alpha and A (as in (b))
        rates.append(2.0 * (view["observer_rate"] - (e2 + e3) / 2.0))
    terms = {}
    for ch, b in view["beta"].items():
        if b > 0.0:
            rates.append(view["sigma"][ch])
            terms[f"sigma/(2 beta) |theta*-theta'|^2 ({ch})"] = (
                view["sigma"][ch] / (2.0 * b) * view["theta_dist2"][ch])
    terms["4 kappa'"] = KAPPA_PRIME * sum(view["kappas"])
    d_a, d_g = view["delta"]["alpha"], view["delta"]["gamma"]
    terms["(eps2+1) delta_alpha^2/(2 eps2)"] = (e2 + 1.0) * d_a * d_a / (2.0 * e2)
    terms["delta_gamma^2"] = d_g * d_g
    terms["A^2/(2 eps3)"] = view["A_bar"] ** 2 / (2.0 * e3)
    c = min(rates)
    return (c if c > 0.0 else math.nan), float(sum(terms.values())), terms


def optimise_epsilons(view: dict, g_lo: float, g_hi: float):
    """eps = (eps1, eps2, eps3) minimising lambda/c subject to (a), (b); None when infeasible.

    Parameters
    ----------
    view : dict
        The theorem's view of a preset (:func:`check_design` builds it).
    g_lo, g_hi : float
        g-underbar and g-bar, 1/s.

    Returns
    -------
    tuple or None
    """
    best, best_val = None, math.inf
    e23 = np.logspace(-8, 0, 33)
    if math.isfinite(view["k_o"]):
        k_o = view["k_o"]
        if k_o <= 1.0:
            return None
        e1_lo, e1_hi = g_hi / (2.0 * (k_o - 1.0)), 2.0 * g_lo / g_hi
        if not e1_lo < e1_hi:
            return None
        e1s = np.geomspace(e1_lo * (1 + 1e-9), e1_hi * (1 - 1e-9), 41)
    else:
        e1s = np.array([1.0])
    for e1 in e1s:
        for e2 in e23:
            for e3 in e23:
                c, lam, _ = _rate_and_lambda((e1, e2, e3), view, g_lo, g_hi)
                if math.isfinite(c) and lam / c < best_val:
                    best, best_val = (float(e1), float(e2), float(e3)), lam / c
    return best


# ---------------------------------------------------------------------------------------------
# The theorem's view of a preset
# ---------------------------------------------------------------------------------------------

def _premise_grid(fuzzy, envelope, h_range):
    V = np.linspace(*fuzzy.V_range, 5)
    a = np.linspace(*fuzzy.alpha_range, 5)
    h = np.linspace(*h_range, 3)
    phi = np.linspace(envelope.phi_act_min, envelope.phi_act_max, 3)
    de = np.radians(np.array([-10.0, 5.0, 15.0]))
    return V, a, h, phi, de


def _unknown_dynamics_bounds(vehicle, fuzzy, envelope, h_range, full: bool, n_truths: int,
                             seed: int) -> dict:
    """F-bar_k: the largest |F_k| (full mode) or |Delta_k| (residual mode) on the premise set,
    sampled over ``n_truths`` random30 truth models."""
    from fahv.control.model import control_gains_at, control_oriented_model_at
    from fahv.vehicle.forces import dynamic_pressure
    from fahv.vehicle.parameters import I_S
    from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

    p0 = vehicle.to_array()
    rng = np.random.default_rng(seed)
    truths = [apply_perturbation(vehicle, uncertainty_case("random30", int(s))).to_array()
              for s in rng.integers(0, 2 ** 31, n_truths)]
    V, a, h, phi, de = _premise_grid(fuzzy, envelope, h_range)
    F = {"V": 0.0, "gamma": 0.0, "q": 0.0}
    for Vi in V:
        for hi in h:
            qS = dynamic_pressure(Vi, hi, p0) * p0[I_S]
            for ai in a:
                for ph in phi:
                    for d in de:
                        fV, fg, fq, *_ = control_oriented_model_at(qS, Vi, ai, 0.0, ph, d, True, p0)
                        gV, gg, gq = control_gains_at(qS, Vi, ai, p0)
                        nom = (fV + gV * ph, fg + gg * ai, fq + gq * d)
                        if full:
                            F["V"] = max(F["V"], abs(fV))
                            F["gamma"] = max(F["gamma"], abs(fg))
                            F["q"] = max(F["q"], abs(fq))
                        for pt in truths:
                            tV, tg, tq, *_ = control_oriented_model_at(qS, Vi, ai, 0.0, ph, d,
                                                                      True, pt)
                            uV, ug, uq = control_gains_at(qS, Vi, ai, pt)
                            tru = (tV + uV * ph, tg + ug * ai, tq + uq * d)
                            F["V"] = max(F["V"], abs(tru[0] - nom[0]) + (abs(fV) if full else 0))
                            F["gamma"] = max(F["gamma"],
                                             abs(tru[1] - nom[1]) + (abs(fg) if full else 0))
                            F["q"] = max(F["q"], abs(tru[2] - nom[2]) + (abs(fq) if full else 0))
    F["alpha"] = F["gamma"]
    return F


def _A_bar(vehicle, fuzzy, envelope, h_range) -> float:
    """Bound of A = (qbar S phi/m)(CT_phi_a3 (a^2 + a a_hat + a_hat^2) + CT_phi_a2 (a + a_hat)
    + CT_phi_a) of (49) over the premise set (alpha and alpha_hat in the alpha range)."""
    from fahv.vehicle.forces import dynamic_pressure
    from fahv.vehicle.parameters import I_CT_PHI_A, I_CT_PHI_A2, I_CT_PHI_A3, I_M, I_S

    p = vehicle.to_array()
    V, a, h, _, _ = _premise_grid(fuzzy, envelope, h_range)
    qS = max(dynamic_pressure(Vi, hi, p) * p[I_S] for Vi in V for hi in h)
    A, B = np.meshgrid(a, a)
    poly = p[I_CT_PHI_A3] * (A * A + A * B + B * B) + p[I_CT_PHI_A2] * (A + B) + p[I_CT_PHI_A]
    return float(qS * envelope.phi_act_max / p[I_M] * np.abs(poly).max())


def _view_fuzzy(settings) -> dict:
    g, rb, ad = settings.gains, settings.robust, settings.adaptation
    return {"observer": "paper (27)-(28)", "k_o": g.k_o,
            "gains": {"k_h": g.k_h, "k_gamma": g.k_gamma, "k_alpha": g.k_alpha, "k_q": g.k_q,
                      "k_V": g.k_V},
            "sigma": {"V": ad.sigma_V, "gamma": ad.sigma_gamma, "alpha": ad.sigma_alpha,
                      "q": ad.sigma_q},
            "beta": {"V": ad.beta_V, "gamma": ad.beta_gamma, "alpha": ad.beta_alpha,
                     "q": ad.beta_q},
            "prior": {"V": ad.theta_prior_V, "gamma": ad.theta_prior_gamma,
                      "alpha": ad.theta_prior_alpha, "q": ad.theta_prior_q},
            "kappas": [g.kappa] * 4, "V_bar": rb.V_bar,
            "delta": {"gamma": rb.eb_gamma, "alpha": rb.eb_alpha},
            "full": settings.mode == "full", "fuzzy": settings.fuzzy}


def _view_robust(settings) -> dict:
    g, ad, ob = settings.gains, settings.adaptation, settings.observer
    # the lift channel learns with the observer's gain; alpha shares it (F_alpha = -F_gamma)
    label = ("robust Kalman-Bucy (R2)-(R3b), h and hdot" if ob.vertical_velocity
             else "robust Kalman-Bucy (R2)-(R3)")
    return {"observer": label, "k_o": math.nan,
            "gains": {"k_h": g.k_h, "k_gamma": g.k_gamma, "k_alpha": g.k_alpha, "k_q": g.k_q,
                      "k_V": g.k_V},
            "sigma": {"V": ad.sigma_V, "gamma": ad.sigma_gamma, "q": ad.sigma_q},
            "beta": {"V": ad.beta_V, "gamma": math.nan, "q": ad.beta_q},
            "prior": {"V": 0.0, "gamma": 0.0, "q": 0.0},
            "kappas": [g.kappa, g.kappa_gamma, g.kappa_alpha, g.kappa], "V_bar": g.V_bar,
            "delta": {"gamma": g.eb_gamma + g.n_sigma * ob.initial_lift,
                      "alpha": g.eb_alpha + g.n_sigma * ob.initial_lift},
            "projection": {"V": ad.bound_V, "gamma": ad.bound_gamma, "q": ad.bound_q},
            "full": False, "fuzzy": settings.fuzzy}


def robust_observer_rates(settings, g_lo: float, g_hi: float, V: float = 7846.4) -> dict:
    """Decay rates of the robust observer's error dynamics at its steady-state Kalman gain.

    The observable part (y, gamma, the attitude-residual combination, bias) over g in
    [g_lo, g_hi] with the observer's model equal to the truth and with the truth's lift slope
    +-30 % off the model's; measured are y (R2) and, with ``observer.vertical_velocity``, gamma
    (R2b).

    Parameters
    ----------
    settings : RobustSettings
    g_lo, g_hi : float
        Range of the lift slope, 1/s.
    V : float
        Velocity of the measurement scaling, ft/s.

    Returns
    -------
    dict
        ``slowest`` (1/s, the smallest decay rate over the cases), ``cases`` [(g, truth factor,
        slowest rate)].
    """
    from scipy.linalg import solve_continuous_are

    ob = settings.observer
    r = ob.altitude_noise ** 2 * ob.sample_time / V ** 2
    r_z = ob.vertical_velocity_noise ** 2 * ob.sample_time / V ** 2
    n_y = 2 if ob.vertical_velocity else 1
    R = np.diag([r, r_z][:n_y])
    q_b = math.radians(ob.bias_walk_deg) ** 2 if ob.estimate_bias else 1e-30
    cases = []
    for G in np.linspace(g_lo, g_hi, 5):
        # observable reduced model: [y, gamma, w = G theta + d, b]
        A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, -G, 1.0, 0.0], [0.0, 0.0, 0.0, -G],
                      [0.0, 0.0, 0.0, 0.0]])
        C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])[:n_y]
        Q = np.diag([0.0, 0.0, ob.lift_walk ** 2 + G * G * math.radians(ob.gyro_noise_deg) ** 2
                     * ob.sample_time, q_b])
        P = solve_continuous_are(A.T, C.T, Q + 1e-30 * np.eye(4), R)
        L = P @ C.T @ np.linalg.inv(R)
        for factor in (0.7, 1.0, 1.3):
            At = A.copy()
            At[1, 1] = -G * factor
            ev = np.linalg.eigvals(At - L @ C)
            cases.append((float(G), factor, float(-ev.real.max())))
    return {"slowest": min(c[2] for c in cases), "cases": cases}


def _exact_altitude_rate(settings, g_lo: float, g_hi: float) -> float | None:
    """The slowest decay of the exact-altitude observer (R3c), or None when it is off."""
    if not settings.exact_altitude.enabled:
        return None
    return robust_observer_rates(settings.exact_altitude_settings(), g_lo, g_hi)["slowest"]


def check_design(controller: str = "default", *, vehicle=None, envelope=None, scenarios=None,
                 n_truths: int = 60, seed: int = 0) -> DesignCheck:
    """Check a preset against Theorem 1 (module docstring).

    Parameters
    ----------
    controller : str
        Preset name (``default``, ``full-scaled``, ``paper``, ``nominal-backstepping``,
        ``robust``, ``robust-ins``) or a settings file of the paper's controller.
    vehicle : VehicleParameters, optional
        Nominal set (default: the shipped one).
    envelope : Envelope, optional
        Flight envelope.
    scenarios : sequence, optional
        Manoeuvres for the g_gamma bound (default: every shipped scenario).
    n_truths : int
        Random30 truth models sampled for F-bar_k.
    seed : int
        Seed of those draws.

    Returns
    -------
    DesignCheck

    Raises
    ------
    ConfigError
        For an unknown preset or file.
    """
    from fahv.control.presets import block_preset
    from fahv.control.robust import RobustController
    from fahv.control.settings import load_controller
    from fahv.vehicle.envelope import Envelope
    from fahv.vehicle.parameters import default_parameters

    vehicle = vehicle or default_parameters()
    envelope = envelope or Envelope()
    block = block_preset(controller) if isinstance(controller, str) else None
    notes: list[str] = []
    if isinstance(block, RobustController):
        settings = block.settings
        view = _view_robust(settings)
        notes.append("robust (ours): the theorem's observer conditions (a), (b) are replaced by "
                     "the decay of its own observer; beta_gamma is the observer's gain")
    elif block is not None:
        raise ConfigError("the design checker knows the paper's controller and the robust "
                          f"presets ('robust', 'robust-ins'), not {controller!r}")
    else:
        settings = load_controller(controller)
        view = _view_fuzzy(settings)
    gb = g_gamma_bounds(vehicle, envelope, scenarios)
    g_lo, g_hi = gb["manoeuvre"]
    h_range = (80000.0, 100000.0)
    F = _unknown_dynamics_bounds(vehicle, settings.fuzzy, envelope, h_range, view["full"],
                                 n_truths, seed)
    M2, M3 = settings.fuzzy.n_sets ** 2, settings.fuzzy.n_sets ** 3
    sizes = {"V": M2, "gamma": M2, "alpha": M2, "q": M3}
    view["theta_dist2"] = {}
    for ch in view["beta"]:
        bound = view.get("projection", {}).get(ch, F[ch])
        view["theta_dist2"][ch] = sizes[ch] * (bound + abs(view["prior"][ch])) ** 2
    view["A_bar"] = _A_bar(vehicle, settings.fuzzy, envelope, h_range)
    if not math.isfinite(view["k_o"]):
        rates = robust_observer_rates(settings, g_lo, g_hi)
        view["observer_rate"] = rates["slowest"]
        view["beta"]["gamma"] = 1.0   # the observer's learning gain is positive by construction
        notes.append(f"robust observer: slowest observable decay {rates['slowest']:.3g} 1/s over "
                     f"g_gamma in [{g_lo:.3g}, {g_hi:.3g}] 1/s with the lift slope 0.7-1.3 x")
    eps = optimise_epsilons(view, g_lo, g_hi)
    trial = eps or (1.0, 1.0, 1.0)
    conditions = theorem_conditions(view["k_o"], g_lo, g_hi, trial, view["gains"],
                                    view["sigma"], view["beta"])
    if not math.isfinite(view["k_o"]):
        rate = view["observer_rate"]
        conditions.insert(0, Condition("(a, b) robust observer", "slowest decay rate > 0", rate,
                                       rate > 0.0))
        exact = _exact_altitude_rate(settings, g_lo, g_hi)
        if exact is not None:
            conditions.insert(1, Condition("(a, b) exact-altitude observer (R3c)",
                                           "slowest decay rate > 0", exact, exact > 0.0))
            notes.append(f"exact-altitude observer (R3c), flown when the altitude sensor is "
                         f"exact: slowest observable decay {exact:.3g} 1/s")
    elif eps is None:
        notes.append("no eps1 satisfies (a) and (b): g_max/(2 (k_o - 1)) >= 2 g_min/g_max")
    if any(b == 0.0 for b in view["beta"].values()):
        notes.append("adaptation off (beta_k = 0): the theorem's W has no theta terms for it")
    c, lam, terms = _rate_and_lambda(trial, view, g_lo, g_hi)
    if not all(cd.holds for cd in conditions):
        c = math.nan
    terms.update({"F_bar": F, "A_bar": view["A_bar"], "delta_bar": view["delta"]})
    W = lam / c if math.isfinite(c) else math.nan
    bounds = {"W": W, "e_V": math.sqrt(2.0 * W) if math.isfinite(W) else math.nan,
              "e_h": view["V_bar"] * math.sqrt(2.0 * W) if math.isfinite(W) else math.nan}
    return DesignCheck(controller=str(controller), observer=view["observer"],
                       g_gamma={"envelope": gb["envelope"], "manoeuvre": gb["manoeuvre"]},
                       conditions=conditions, epsilons=eps, c=c, lam=lam, terms=terms,
                       bounds=bounds, notes=notes)


def render_design_check(check: DesignCheck) -> str:
    """The result as Markdown: g_gamma bounds, the conditions, eps, c, lambda, bounds, notes.

    Parameters
    ----------
    check : DesignCheck

    Returns
    -------
    str
    """
    ge, gm = check.g_gamma["envelope"], check.g_gamma["manoeuvre"]
    lines = [f"## Design check of `{check.controller}` ({check.observer})", "",
             f"g_gamma over the envelope: [{ge[0]:.4g}, {ge[1]:.4g}] 1/s; over the manoeuvres: "
             f"[{gm[0]:.4g}, {gm[1]:.4g}] 1/s (used)", "",
             "| condition | expression | value | holds |", "|---|---|---:|---|"]
    for c in check.conditions:
        lines.append(f"| {c.name} | {c.expression} | {c.value:.4g} | "
                     f"{'yes' if c.holds else 'NO'} |")
    eps = ", ".join(f"{e:.3g}" for e in check.epsilons) if check.epsilons else "none"
    if check.epsilons and not check.observer.startswith("paper"):
        eps = "n/a (no eps1 without (27)), " + ", ".join(f"{e:.3g}" for e in check.epsilons[1:])
    lines += ["", f"eps1, eps2, eps3 = {eps}", f"c = {check.c:.4g} 1/s, lambda = {check.lam:.4g}",
              f"ultimate bounds: W <= {check.bounds['W']:.4g}, |e_V| <= "
              f"{check.bounds['e_V']:.4g} ft/s, |e_h| <= {check.bounds['e_h']:.4g} ft",
              f"all conditions hold: {'yes' if check.all_hold else 'NO'}"]
    for n in check.notes:
        lines.append(f"- {n}")
    return "\n".join(lines) + "\n"


def to_jsonable(obj: Any) -> Any:
    """Nested results with NaN/inf as None (JSON has neither)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
