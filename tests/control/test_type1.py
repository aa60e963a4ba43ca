"""The ``type1`` preset: the default design with type-1 fuzzy sets (sigma_ratio = 1).

Checks that the preset is the default preset with only the footprint of uncertainty removed, that
a run with it is bit-identical to the default preset with ``fuzzy.sigma_ratio`` overridden to 1,
and that the interval type-2 systems collapse to type-1 systems (y_l = y_r = the ordinary
weighted average of the rule consequents) when the footprint is zero.
"""

from __future__ import annotations

import numpy as np
import pytest

from fahv.control.fuzzy_backstepping import FuzzyBacksteppingController
from fahv.control.settings import PRESETS, controller_preset
from fahv.fuzzy.system import grid_system
from fahv.sim import simulate
from fahv.sim.scenario import paper_scenario


def test_type1_is_default_with_sigma_ratio_one():
    t1 = controller_preset("type1")
    d = controller_preset("default")
    assert "type1" in PRESETS
    assert t1.fuzzy.sigma_ratio == 1.0
    assert d.fuzzy.sigma_ratio < 1.0          # otherwise the comparison would be empty
    expected = d.replace(fuzzy__sigma_ratio=1.0, name="type1", description=t1.description)
    assert t1 == expected


def test_type1_run_bit_identical_to_default_override():
    sc = paper_scenario(duration=4.0, settle_time=1.0, uncertainty="plus30")
    r1 = simulate(controller="type1", scenario=sc)
    override = controller_preset("default").replace(fuzzy__sigma_ratio=1.0)
    r2 = simulate(controller=override, scenario=sc)
    assert r1.completed and r2.completed
    assert r1.columns == r2.columns
    for name in r1.columns:
        np.testing.assert_array_equal(r1[name], r2[name], err_msg=name)
    # the footprint changes the run: the default preset is not the same controller
    r0 = simulate(controller="default", scenario=sc)
    assert not np.array_equal(r0["fuzzy_q"], r1["fuzzy_q"])


def _type1_reference(x, ranges, n_sets, width, theta):
    """Ordinary type-1 TSK output: product of Gaussians at the upper sigma, weighted average."""
    centres = [np.linspace(lo, hi, n_sets) for lo, hi in ranges]
    sig = [width * (hi - lo) / (n_sets - 1) for lo, hi in ranges]
    grades = [np.exp(-0.5 * ((xi - c) / s) ** 2) for xi, c, s in zip(x, centres, sig)]
    # rules in grid order: the last input varies fastest
    f = grades[0]
    for g in grades[1:]:
        f = np.multiply.outer(f, g)
    f = f.ravel()
    return float(f @ theta / f.sum()), f / f.sum()


@pytest.mark.parametrize("method", ["exact", "km", "ekm", "eiasc"])
def test_it2_collapses_to_type1_without_footprint(method):
    fz = controller_preset("type1").fuzzy
    ranges = [fz.V_range, fz.alpha_range, fz.gamma_range]
    fls = grid_system(ranges, n_sets=fz.n_sets, width=fz.width, sigma_ratio=fz.sigma_ratio)
    fls_it2 = grid_system(ranges, n_sets=fz.n_sets, width=fz.width, sigma_ratio=0.7)
    rng = np.random.default_rng(5)
    widened = 0
    for _ in range(50):
        x = np.array([rng.uniform(*r) for r in ranges])
        theta = rng.normal(size=fls.n_rules)
        out = fls.evaluate(x, theta=theta, method=method)
        y_ref, phi_ref = _type1_reference(x, ranges, fz.n_sets, fz.width, theta)
        assert out.y_l == pytest.approx(out.y_r, rel=1e-12, abs=1e-13)
        assert out.y == pytest.approx(y_ref, rel=1e-12, abs=1e-13)
        np.testing.assert_allclose(out.phi, phi_ref, rtol=1e-12, atol=1e-15)
        # with the default footprint the interval is not degenerate
        o2 = fls_it2.evaluate(x, theta=theta, method=method)
        widened += o2.y_r - o2.y_l > 1e-3 * np.ptp(theta)
    assert widened == 50


def test_type1_controller_premises_have_equal_bounds():
    """The packed premises of the type1 controller: lower sigma equals upper sigma for every set."""
    block = FuzzyBacksteppingController(controller_preset("type1"))
    kinds2, mf2, _, kinds3, mf3, _ = block.premise_arrays()
    for mf in (mf2, mf3):
        # uncertain-std Gaussian rows: (c, c, sigma_lo, sigma_hi)
        np.testing.assert_array_equal(mf[..., 2], mf[..., 3])
    d = FuzzyBacksteppingController(controller_preset("default")).premise_arrays()
    assert np.all(d[1][..., 2] < d[1][..., 3])
