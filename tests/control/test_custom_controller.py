"""The controller contract: a user's own controller block (examples/custom_linear_controller.py)
flies the paper scenario through the same compiled loop, and sees only its measurements."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from fahv.sim import loop as lp
from fahv.sim.requirements import check_requirements
from fahv.sim.run import simulate
from fahv.sim.scenario import paper_scenario

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "custom_linear_controller.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("custom_linear_controller", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod    # numba resolves the kernel's module by name
    spec.loader.exec_module(mod)
    return mod


def test_user_lqr_controller_flies_the_paper_scenario(example):
    r = simulate(controller=example.LinearLQRController(), scenario=paper_scenario())
    assert r.status == "completed", r.message
    checked = {c["name"]: c for c in check_requirements(r.metrics, "nominal")}
    for name in ("altitude_tracking_settled", "velocity_tracking_settled",
                 "altitude_tracking_run", "velocity_tracking_run", "inputs_off_limits_settled",
                 "bending_bounded", "no_sustained_oscillation", "inside_envelope"):
        assert checked[name]["ok"], checked[name]
    # it makes no alpha/gamma estimates: the estimation measures are not available, not zero
    assert np.isnan(r.metrics["max_abs_alpha_error_settled"])
    assert r.config["controller"]["name"] == "user-lqr"
    assert "int_e_h" in r.columns and "alpha_hat_lqr" in r.columns


def test_controller_sees_measurements_not_the_plant(example):
    """With a bias on the altitude sensor the controller holds the biased altitude: it flies on
    what it measures."""
    sc = paper_scenario(duration=120.0, profile_overrides={"sensors": {"h": {"bias": 2.0}}})
    r = simulate(controller=example.LinearLQRController(), scenario=sc)
    assert r.completed
    assert np.mean(r["e_h"][r.t > 100.0]) == pytest.approx(-2.0, abs=0.2)
    assert np.allclose(r["y_h"] - r["h"], 2.0)


def test_kernels_from_files_are_cached_and_from_main_are_not(example):
    tag, cacheable = lp._kernel_tag(example.lqr_step)
    assert cacheable and "lqr_step" in tag
    from numba import njit

    ns = {"__name__": "__main__"}
    exec("def k(t, xc, y, r, pc, data, work, u, dxc, diag):\n    pass\n", ns)
    assert lp._kernel_tag(njit(ns["k"]))[1] is False
