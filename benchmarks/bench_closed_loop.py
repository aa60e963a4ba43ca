"""Closed-loop speed: one paper-scenario run (300 s) against solve_ivp and python-control.

Usage: python benchmarks/bench_closed_loop.py [--duration 300] [--repeat 3]

Prints the machine, our compiled RK4 run (wall time, real-time factor), the same closed loop
integrated by scipy's solve_ivp (RK45, rtol 1e-8) calling the same compiled right-hand side from
Python, and by python-control's input_output_response; each with its accuracy (max |h - h_ref|,
max |V - V_ref|) against a fine reference (our RK4 at dt/8), and our speed as a ratio to each.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

from fahv.sim import loop as lp  # noqa: E402
from fahv.sim.run import prepare, run_prepared  # noqa: E402
from fahv.sim.scenario import paper_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--case", default="nominal")
    ap.add_argument("--skip-peers", action="store_true")
    args = ap.parse_args()
    print_machine()
    sc = paper_scenario(duration=args.duration, uncertainty=args.case)
    print(f"scenario: paper, {args.case}, {sc.duration} s, RK4 dt = {sc.dt} s "
          f"({sc.n_steps} steps), output every {sc.output_dt} s")

    run = prepare(scenario=sc)
    t0 = time.perf_counter()
    run_prepared(run)
    print(f"first call (load/compile): {time.perf_counter() - t0:.2f} s")
    walls = []
    for _ in range(args.repeat):
        r = run_prepared(run)
        walls.append(r.wall_time)
    ours = min(walls)
    print(f"fahv RK4 (compiled loop): best of {args.repeat}: {ours:.3f} s  "
          f"-> {sc.duration / ours:.0f} x real time; per step {ours / sc.n_steps * 1e6:.2f} us")

    ref = run_prepared(prepare(scenario=sc.replace(dt=sc.dt / 8)))
    t_ref, h_ref, V_ref = ref.t, ref["h"], ref["V"]
    err_h = np.max(np.abs(r["h"] - h_ref))
    err_V = np.max(np.abs(r["V"] - V_ref))
    print(f"  accuracy vs RK4 at dt/8: max|dh| = {err_h:.2e} ft, max|dV| = {err_V:.2e} ft/s")
    if args.skip_peers:
        return

    # the same right-hand side, called from Python
    z0 = run.z0.copy()
    pl = run.blocks[4]
    u0 = np.array([pl[lp.LP_PHI0], pl[lp.LP_DELTA_E0]])
    scratch = (np.zeros(int(pl[lp.LP_N_WORK])), np.zeros(4), np.zeros(6), u0.copy(), u0.copy(),
               u0.copy(), np.zeros((4, 1)), np.zeros(4), np.zeros(4), np.zeros(1))
    nodiag = np.zeros(0)
    ncalls = [0]

    def f(t, z):
        ncalls[0] += 1
        dz = np.zeros_like(z)
        run.loop.rhs(t, z, 0, run.all_blocks, run.ctrl, scratch, dz, nodiag, nodiag)
        return dz

    from scipy.integrate import solve_ivp

    t0 = time.perf_counter()
    sol = solve_ivp(f, (0.0, sc.duration), z0, method="RK45", rtol=1e-8, atol=1e-10,
                    t_eval=t_ref)
    w_ivp = time.perf_counter() - t0
    ok = sol.status == 0
    e_h = np.max(np.abs(sol.y[1] - h_ref[: sol.y.shape[1]])) if ok else float("nan")
    e_V = np.max(np.abs(sol.y[0] - V_ref[: sol.y.shape[1]])) if ok else float("nan")
    print(f"scipy solve_ivp RK45 rtol 1e-8 (same rhs from Python): {w_ivp:.2f} s, "
          f"{ncalls[0]} rhs calls, status {sol.status}; max|dh| = {e_h:.2e} ft, "
          f"max|dV| = {e_V:.2e} ft/s; fahv is {w_ivp / ours:.0f} x faster")

    import control as ct

    ncalls[0] = 0
    sys_cl = ct.nlsys(lambda t, x, u, params: f(t, x), lambda t, x, u, params: x[[0, 1]],
                      states=z0.size, inputs=0, outputs=2, name="fahv_closed_loop")
    t0 = time.perf_counter()
    resp = ct.input_output_response(sys_cl, t_ref, 0, X0=z0, solve_ivp_method="RK45",
                                    solve_ivp_kwargs={"rtol": 1e-8, "atol": 1e-10})
    w_ct = time.perf_counter() - t0
    y = resp.outputs
    e_h = np.max(np.abs(y[1] - h_ref))
    e_V = np.max(np.abs(y[0] - V_ref))
    print(f"python-control input_output_response (RK45, rtol 1e-8): {w_ct:.2f} s, "
          f"{ncalls[0]} rhs calls; max|dh| = {e_h:.2e} ft, max|dV| = {e_V:.2e} ft/s; "
          f"fahv is {w_ct / ours:.0f} x faster")


if __name__ == "__main__":
    main()
