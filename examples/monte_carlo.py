"""A small Monte Carlo study of the default controller under random30 coefficient errors.

python examples/monte_carlo.py [N_RUNS] [OUT_DIR]
"""

import sys

from fahv.sim.montecarlo import run_monte_carlo, write_report

n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
out = sys.argv[2] if len(sys.argv) > 2 else "mc_out"
res = run_monte_carlo(n, uncertainty="random30", seed=1, out_dir=out)
write_report(res, out)
df = res.to_dataframe()
print(df[["run", "status", "max_abs_e_h_settled", "max_abs_e_V_settled", "net_direct_lift",
          "success"]])
print("success rate:", res.success_rate)
