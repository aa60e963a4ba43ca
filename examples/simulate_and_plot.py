"""Fly the paper scenario with +30 % aerodynamic uncertainty and plot it.

python examples/simulate_and_plot.py [OUT_DIR]
"""

import sys
from pathlib import Path

from fahv.plots import figure_states, figure_tracking, save_figure
from fahv.sim import paper_scenario, simulate

out = Path(sys.argv[1] if len(sys.argv) > 1 else "example_out")
result = simulate(controller="default", scenario=paper_scenario(uncertainty="plus30"))
print(result.status, {k: round(v, 4) for k, v in result.metrics.items() if isinstance(v, float)})
result.save(out, formats=("parquet", "mat"), stem="plus30")
save_figure(figure_tracking({"plus30": result}), out / "tracking")
save_figure(figure_states({"plus30": result}), out / "states")
print(f"wrote {out}")
