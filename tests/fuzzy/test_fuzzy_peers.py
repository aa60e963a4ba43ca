"""Agreement with independent implementations on the same rule bases.

PyIT2FLS's ``IT2TSK`` (EIASC in Python; its C extension is not installed here, and its other
type reducers are known to be wrong, SPEC 3) and ferrifuzz's IT2 centre-of-sets reduction.
"""

import numpy as np
import pytest

from fahv.fuzzy import GaussianUncertainMean, GaussianUncertainStd, IT2FLS, InputVariable, RuleBase
from fahv.fuzzy import grid_system

pyit2fls = pytest.importorskip("pyit2fls")


def to_it2tsk(fls: IT2FLS, theta):
    """The same sets, rules and consequents as a PyIT2FLS IT2TSK (product t-norm)."""
    P = pyit2fls
    domain = np.linspace(-1.0, 1.0, 3)       # used by PyIT2FLS only for plotting
    sets = []
    for v in fls.inputs:
        row = []
        for s in v.sets:
            if isinstance(s, GaussianUncertainStd):
                prm = [s.center, s.sigma_lo, s.sigma_hi, 1.0]
                row.append(P.IT2FS(domain, P.gauss_uncert_std_umf, prm, P.gauss_uncert_std_lmf, prm))
            else:
                prm = [s.mean_lo, s.mean_hi, s.sigma, 1.0]
                row.append(P.IT2FS(domain, P.gauss_uncert_mean_umf, prm,
                                   P.gauss_uncert_mean_lmf, prm))
        sets.append(row)
    tsk = P.IT2TSK(P.product_t_norm, P.max_s_norm)
    for v in fls.inputs:
        tsk.add_input_variable(v.name)
    tsk.add_output_variable("y")
    zero = {v.name: 0.0 for v in fls.inputs}
    for r, row in enumerate(fls.rules.antecedents):
        tsk.add_rule([(v.name, sets[i][j]) for i, (v, j) in enumerate(zip(fls.inputs, row))],
                     [("y", {"const": float(theta[r]), **zero})])
    return tsk


def _random_fls(rng):
    p = int(rng.integers(1, 4))
    inputs = []
    for i in range(p):
        n = int(rng.integers(1, 4))
        sets = []
        for j in range(n):
            if rng.random() < 0.5:
                c1 = rng.normal()
                sets.append(GaussianUncertainMean(c1, c1 + rng.uniform(0, 0.8),
                                                  rng.uniform(0.3, 1.2), f"m{j}"))
            else:
                s_hi = rng.uniform(0.3, 1.2)
                sets.append(GaussianUncertainStd(rng.normal(), s_hi * rng.uniform(0.3, 1.0),
                                                 s_hi, f"s{j}"))
        inputs.append(InputVariable(f"x{i}", tuple(sets)))
    rules = RuleBase.grid([v.n_sets for v in inputs])
    if rng.random() < 0.4 and rules.n_rules > 2:
        keep = [row for row in rules.antecedents if rng.random() < 0.7] or [rules.antecedents[0]]
        rules = RuleBase.from_list(keep)
    return IT2FLS(tuple(inputs), rules)


def test_agreement_with_pyit2fls_it2tsk_on_random_rule_bases():
    rng = np.random.default_rng(2024)
    n = 0
    for _ in range(40):
        fls = _random_fls(rng)
        theta = rng.normal(size=fls.n_rules) * 5.0
        tsk = to_it2tsk(fls, theta)
        for _ in range(10):
            x = rng.normal(size=fls.n_inputs)
            ours = fls.evaluate(x, theta=theta, method="exact")
            theirs = tsk.evaluate({v.name: float(xi) for v, xi in zip(fls.inputs, x)})["y"]
            # EIASC stops with math.isclose (rel 1e-9) in PyIT2FLS.
            assert ours.y == pytest.approx(float(theirs), rel=1e-9, abs=1e-9)
            n += 1
    assert n == 400


def test_agreement_with_pyit2fls_on_the_controller_grid():
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3)
    rng = np.random.default_rng(3)
    theta = rng.normal(size=27)
    tsk = to_it2tsk(fls, theta)
    X = rng.uniform([7600, -0.02, -0.03], [9100, 0.08, 0.03], size=(50, 3))
    ours = fls(X, theta=theta)
    theirs = [tsk.evaluate({"x1": a, "x2": b, "x3": c})["y"] for a, b, c in X]
    np.testing.assert_allclose(ours, np.array(theirs, float), rtol=1e-9, atol=1e-12)


def test_agreement_with_ferrifuzz_cos_interval():
    ff = pytest.importorskip("ferrifuzz")
    fls = grid_system([(-1.0, 1.0), (0.0, 3.0)], n_sets=3, sigma_ratio=0.6)
    rng = np.random.default_rng(4)
    theta = rng.normal(size=fls.n_rules) * 3.0
    sysff = ff.FuzzySystem(and_method="product", type="it2", type_reduction="cos",
                           clamp_inputs=False)
    for v in fls.inputs:
        var = ff.Variable(v.name, -10.0, 10.0)
        for s in v.sets:
            var[s.name] = ff.mf.it2(ff.mf.gaussian(s.center, s.sigma_hi),
                                    ff.mf.gaussian(s.center, s.sigma_lo))
        sysff.add_input(var)
    out = ff.Variable("y", -100.0, 100.0)
    for r in range(fls.n_rules):
        out[f"r{r}"] = ff.mf.singleton(float(theta[r]))
    sysff.add_output(out)
    for r, row in enumerate(fls.rules.antecedents):
        cond = " AND ".join(f"{v.name} IS {v.sets[j].name}" for v, j in zip(fls.inputs, row))
        sysff.add_rule(f"IF {cond} THEN y IS r{r}")
    for _ in range(50):
        x = rng.uniform([-1.5, -0.5], [1.5, 3.5])
        ours = fls.evaluate(x, theta=theta)
        yl, yr = sysff.compute_interval({"x1": x[0], "x2": x[1]})["y"]
        assert ours.y_l == pytest.approx(yl, abs=1e-12)
        assert ours.y_r == pytest.approx(yr, abs=1e-12)
