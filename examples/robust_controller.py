"""The robust controller (ours) beside the paper's ``default`` preset in the realistic profile.

Flies the paper scenario with 30 % less aerodynamics (``minus30``) through a 100 Hz flight computer
with a one-sample delay, noisy sensors and a rate-limited elevator, prints the measures and the
requirements, and runs the design checker of the paper's Theorem 1 on ``robust``.

Run: ``python examples/robust_controller.py``
"""

from fahv.design_check import check_design, render_design_check
from fahv.sim.requirements import check_requirements
from fahv.sim.run import simulate
from fahv.sim.scenario import paper_scenario


def main() -> None:
    """Run both presets, print their measures, then the design check."""
    scenario = paper_scenario(uncertainty="minus30")
    for controller in ("default", "robust"):
        r = simulate(controller=controller, scenario=scenario, profile="realistic")
        m = r.metrics
        print(f"{controller}: {r.status} {r.message[:70]}")
        print(f"  max |e_h| {m['max_abs_e_h']:.2f} ft, max |e_V| {m['max_abs_e_V']:.2f} ft/s, "
              f"alpha estimate error after 10 s {m['max_abs_alpha_error_settled_deg']:.3f} deg, "
              f"oscillation {m['rms_q_hp_final_deg']:.3f} deg/s")
        failed = [c["name"] for c in check_requirements(m, "minus30") if not c["ok"]]
        print(f"  requirements not met: {', '.join(failed) or 'none'}")
    print(render_design_check(check_design("robust")))


if __name__ == "__main__":
    main()
