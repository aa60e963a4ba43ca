"""How small can the altitude transient of a manoeuvre's start be? (issue 13, docs/robust.md)

An open-loop *oracle*: it knows the truth model exactly and plans the whole elevator and fuel
history of the first ``--horizon`` seconds ahead, on the truth's equations of motion (1)-(6) with
the profile's actuators (the ``realistic`` elevator servo with its rate limit, the one-sample
computation delay and the fuel lag; the ``ideal`` profile's instant actuators within their
position limits). It minimises the peak altitude error against the prefiltered reference, with
the velocity error kept within 1.9 ft/s and an end state that can go on tracking (climb-rate error
within 1 ft/s, |q| within 0.5 deg/s, elevator at most 17 deg).

No controller that has to learn the model, or measures through noise, can do better than what
the oracle finds; the oracle itself is a local optimiser (L-BFGS-B from a few starts), so its
figure is an upper bound of the least peak, not a proof that less is impossible.

The elevator history is parametrised through a stabilising feedback on the truth's alpha and q,
``delta_e = delta_e(0) + K_a (alpha - alpha_r(t)) + K_q (q - alphadot_r(t))`` with the reference
``alpha_r`` piecewise linear (knots every 0.05 s): a plain open-loop elevator history on the
unstable short period would make the optimisation ill-conditioned. Every elevator history is
reachable this way. The fuel ratio is piecewise linear (knots every 0.25 s).

Run: ``python examples/altitude_oracle.py --profile realistic`` (about 3 minutes);
``--scenario``, ``--case`` and ``--horizon`` choose the manoeuvre.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.optimize import minimize

from fahv.control.robust import RobustController
from fahv.control.robust_settings import load_robust
from fahv.sim.loop import Z_ACT, Z_PLANT
from fahv.sim.run import prepare, run_prepared
from fahv.sim.scenario import load_scenario
from fahv.vehicle.eom import plant_rhs

DT = 0.001                  # s: RK4 step of the oracle's integration
ALPHA_KNOT = 0.05           # s: spacing of the alpha_r knots
PHI_KNOT = 0.25             # s: spacing of the fuel-ratio knots
SAMPLE = 25                 # steps: the peak is taken every 25 ms
E_V_MAX = 1.9               # ft/s: velocity error kept below the 2 ft/s requirement
FEEDBACK_STARTS = ((10.0, 1.0), (6.0, 0.6), (15.0, 1.5))   # (K_a, K_q s): the starts
# end state that can go on tracking
HDOT_END = 1.0              # ft/s
Q_END_DEG = 0.5             # deg/s
DE_END_DEG = 17.0           # deg: 3 deg of the 20 deg limit left for the pitch loop

# columns of the trajectory array
X_DE, X_DE_RATE, X_PHI, X_CMD = 11, 12, 13, 14


@njit(cache=True)
def _derivative(x, cmd, phi_cmd, p, servo, w, z, rate, tau_phi, dx, out):
    de = x[X_DE] if servo else cmd
    plant_rhs(x[:11], x[X_PHI] if servo else phi_cmd, de, p, dx)
    out[:11] = dx
    out[X_DE] = 0.0
    out[X_DE_RATE] = 0.0
    out[X_PHI] = 0.0
    if servo:
        acc = w * w * (cmd - x[X_DE]) - 2.0 * z * w * x[X_DE_RATE]
        if (x[X_DE_RATE] >= rate and acc > 0.0) or (x[X_DE_RATE] <= -rate and acc < 0.0):
            acc = 0.0
        out[X_DE] = x[X_DE_RATE]
        out[X_DE_RATE] = acc
        out[X_PHI] = (phi_cmd - x[X_PHI]) / tau_phi


@njit(cache=True)
def oracle_trajectory(alpha_r, alphadot_r, phi_cmd, x0, p, dt, servo, de_0, w, z, rate, tau_phi,
                      delay_steps, k_a, k_q, de_lim):
    """RK4 of the truth's equations (1)-(6) with the feedback-parametrised elevator command.

    Returns an array (n + 1, 15): the 11 plant states, the servo's deflection and rate, the
    lagged fuel ratio and the elevator command (rad). A state past 35 deg of alpha is frozen.
    """
    n = len(alpha_r) - 1
    out = np.empty((n + 1, 15))
    x = np.empty(14)
    x[:11] = x0
    x[X_DE] = de_0
    x[X_DE_RATE] = 0.0
    x[X_PHI] = phi_cmd[0]
    cmds = np.empty(n + 1)
    dx = np.empty(11)
    k = np.empty((4, 14))
    xs = np.empty(14)
    out[0, :14] = x
    out[0, X_CMD] = de_0
    for i in range(n):
        u = de_0 + k_a * (x[3] - alpha_r[i]) + k_q * (x[4] - alphadot_r[i])
        cmds[i] = min(max(u, -de_lim), de_lim)
        c = cmds[max(i - delay_steps, 0)]
        if abs(x[3]) < 0.6:
            for s in range(4):
                if s == 0:
                    xs[:] = x
                elif s < 3:
                    xs[:] = x + 0.5 * dt * k[s - 1]
                else:
                    xs[:] = x + dt * k[2]
                _derivative(xs, c, phi_cmd[i], p, servo, w, z, rate, tau_phi, dx, k[s])
            x = x + dt / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])
            if servo:
                x[X_DE_RATE] = min(max(x[X_DE_RATE], -rate), rate)
        out[i + 1, :14] = x
        out[i + 1, X_CMD] = c
    return out


@dataclass
class OracleProblem:
    """The truth, the reference and the actuators of one oracle computation."""

    truth: np.ndarray
    x0: np.ndarray
    t: np.ndarray
    h_d: np.ndarray
    hdot_d: np.ndarray
    V_d: np.ndarray
    servo: bool
    de_0: float
    servo_omega: float
    servo_zeta: float
    rate_limit: float
    tau_phi: float
    delay_steps: int
    alpha_knots: np.ndarray
    phi_knots: np.ndarray

    def trajectory(self, u: np.ndarray, k_a: float, k_q: float) -> np.ndarray:
        """The trajectory of the parameters ``u`` (alpha_r knots in deg, then fuel knots)."""
        na = len(self.alpha_knots)
        alpha_r = np.interp(self.t, self.alpha_knots, np.radians(u[:na]))
        phi = np.interp(self.t, self.phi_knots, u[na:])
        return oracle_trajectory(alpha_r, np.gradient(alpha_r, DT), phi, self.x0, self.truth, DT,
                                 self.servo, self.de_0, self.servo_omega, self.servo_zeta,
                                 self.rate_limit, self.tau_phi, self.delay_steps, k_a, k_q,
                                 math.radians(20.0))

    def peak(self, X: np.ndarray) -> float:
        """Peak |h - h_d| (ft) over the horizon."""
        return float(np.abs(X[:, 1] - self.h_d).max())

    def cost(self, u: np.ndarray, k_a: float, k_q: float) -> float:
        """A smooth peak (16-norm of the sampled |e_h|) plus penalties of the constraints."""
        X = self.trajectory(u, k_a, k_q)
        e_h = X[::SAMPLE, 1] - self.h_d[::SAMPLE]
        e_V = X[::SAMPLE, 0] - self.V_d[::SAMPLE]
        hdot_err = X[-1, 0] * math.sin(X[-1, 2]) - self.hdot_d[-1]
        de_end = math.degrees(X[-1, X_DE] if self.servo else X[-1, X_CMD])
        penalty = 10.0 * np.sum(np.maximum(np.abs(e_V) - E_V_MAX, 0.0) ** 2)
        penalty += 10.0 * max(abs(hdot_err) - HDOT_END, 0.0) ** 2
        penalty += 10.0 * max(abs(math.degrees(X[-1, 4])) - Q_END_DEG, 0.0) ** 2
        penalty += 10.0 * max(de_end - DE_END_DEG, 0.0) ** 2
        penalty += float(np.sum(np.maximum(np.degrees(X[:, 3]) - 8.0, 0.0)))
        return float(np.mean(np.abs(e_h) ** 16) ** (1.0 / 16.0)) + penalty


def build_problem(scenario: str, case: str, profile: str, horizon: float,
                  preset: str = "robust-ins") -> tuple[OracleProblem, object]:
    """The oracle problem, and the preset's own run over the horizon (the first start); the
    truth and the initial state are the prepared run's own."""
    sc = load_scenario(scenario).replace(uncertainty=case, duration=horizon + 1.0,
                                         output_dt=0.005, settle_time=1.0)
    prepared = prepare(None, RobustController(load_robust(preset)), sc, profile=profile)
    run = run_prepared(prepared)
    prof = prepared.profile
    el, fuel = prof.actuators.elevator, prof.actuators.fuel
    servo = el.model != "ideal"
    delay = 1.0 / prof.flight_computer.rate if prof.flight_computer.computation_delay else 0.0
    t = np.arange(int(round(horizon / DT)) + 1) * DT
    tr = run["t"]
    problem = OracleProblem(
        truth=prepared.p_truth, x0=prepared.z0[Z_PLANT:Z_ACT].copy(), t=t,
        h_d=np.interp(t, tr, run["h_d"]), hdot_d=np.interp(t, tr, run["hdot_d"]),
        V_d=np.interp(t, tr, run["V_d"]), servo=servo, de_0=float(run["delta_e"][0]),
        servo_omega=el.bandwidth if servo else 0.0, servo_zeta=el.damping if servo else 0.0,
        rate_limit=math.radians(el.rate_limit_deg) if servo else 0.0,
        tau_phi=fuel.time_constant if fuel.model != "ideal" else 1.0,
        delay_steps=int(round(delay / DT)),
        alpha_knots=np.arange(0.0, horizon + 1e-9, ALPHA_KNOT),
        phi_knots=np.arange(0.0, horizon + 1e-9, PHI_KNOT))
    return problem, run


def first_guess(problem: OracleProblem, run, k_a: float, k_q: float) -> np.ndarray:
    """The alpha_r and fuel knots that make the feedback repeat the preset's run."""
    tr = run["t"]
    alpha, q = run["alpha"], run["q"]
    de = run["delta_e_cmd"] if problem.servo else run["delta_e"]
    alpha_r = alpha + k_q * (q - np.gradient(alpha, tr)) / k_a - (de - problem.de_0) / k_a
    return np.r_[np.degrees(np.interp(problem.alpha_knots, tr, alpha_r)),
                 np.interp(problem.phi_knots, tr, run["phi"])]


def optimise(problem: OracleProblem, u0: np.ndarray, k_a: float, k_q: float,
             rounds: int = 3, maxiter: int = 400) -> np.ndarray:
    """L-BFGS-B (forward-difference gradient) on the cost, restarted ``rounds`` times."""
    na = len(problem.alpha_knots)
    bounds = [(a - 3.0, a + 3.0) for a in u0[:na]] + [(0.05, 1.2)] * (len(u0) - na)

    def fun(u):
        f0 = problem.cost(u, k_a, k_q)
        grad = np.empty(len(u))
        for i in range(len(u)):
            w = u.copy()
            w[i] += 1e-4
            grad[i] = (problem.cost(w, k_a, k_q) - f0) / 1e-4
        return f0, grad

    u = u0
    for _ in range(rounds):
        u = minimize(fun, u, jac=True, method="L-BFGS-B", bounds=bounds,
                     options=dict(maxiter=maxiter)).x
    return u


def summary(problem: OracleProblem, X: np.ndarray) -> dict[str, float]:
    """Peak errors and extremes of a trajectory, in ft, ft/s and deg."""
    return {"peak_e_h": problem.peak(X),
            "peak_e_V": float(np.abs(X[:, 0] - problem.V_d).max()),
            "alpha_max": math.degrees(X[:, 3].max()), "q_max": math.degrees(X[:, 4].max()),
            "de_max": math.degrees((X[:, X_DE] if problem.servo else X[:, X_CMD]).max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="paper-prefilters-0.06")
    ap.add_argument("--case", default="minus30", choices=("nominal", "plus30", "minus30"))
    ap.add_argument("--profile", default="realistic", choices=("ideal", "realistic"))
    ap.add_argument("--horizon", type=float, default=2.5, help="s (default 2.5)")
    ap.add_argument("--controller", default="robust-ins", choices=("robust", "robust-ins"),
                    help="the preset whose run is compared (and is the first start)")
    ap.add_argument("--table", action="store_true",
                    help="also print the best flight every 0.1 s")
    args = ap.parse_args()
    problem, run = build_problem(args.scenario, args.case, args.profile, args.horizon,
                                 args.controller)
    own = float(np.abs(run["h"] - run["h_d"])[run["t"] <= args.horizon].max())
    print(f"{args.scenario} {args.case}, {args.profile} loop, first {args.horizon} s "
          "(truth model known exactly, substitute coefficients of the vehicle data)")
    print(f"{args.controller}: peak |e_h| {own:.2f} ft")
    best = None
    for k_a, k_q in FEEDBACK_STARTS:
        u = optimise(problem, first_guess(problem, run, k_a, k_q), k_a, k_q)
        s = summary(problem, problem.trajectory(u, k_a, k_q))
        print(f"oracle start K_a {k_a:g}, K_q {k_q:g} s: peak |e_h| {s['peak_e_h']:.2f} ft, "
              f"|e_V| {s['peak_e_V']:.2f} ft/s, alpha max {s['alpha_max']:.2f} deg, "
              f"q max {s['q_max']:.1f} deg/s, elevator max {s['de_max']:.1f} deg", flush=True)
        if best is None or s["peak_e_h"] < best["peak_e_h"]:
            best, best_X = s, problem.trajectory(u, k_a, k_q)
            best_phi = np.interp(problem.t, problem.phi_knots, u[len(problem.alpha_knots):])
    print(f"least peak found: {best['peak_e_h']:.2f} ft")
    if args.table:
        X, de = best_X, best_X[:, X_DE] if problem.servo else best_X[:, X_CMD]
        print("t (s) | e_h (ft) | e_V (ft/s) | alpha (deg) | q (deg/s) | elevator (deg) | phi")
        for i in range(0, len(problem.t), 100):
            print(f"{problem.t[i]:.1f} | {X[i, 1] - problem.h_d[i]:.2f} | "
                  f"{X[i, 0] - problem.V_d[i]:.2f} | {math.degrees(X[i, 3]):.2f} | "
                  f"{math.degrees(X[i, 4]):.1f} | {math.degrees(de[i]):.1f} | {best_phi[i]:.2f}")


if __name__ == "__main__":
    main()
