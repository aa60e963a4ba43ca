"""Trapezoidal/triangular IT2 sets, first-order TSK consequents, TOML save/load, plots."""

import tomllib

import matplotlib
import numpy as np
import pytest

from fahv.fuzzy import (GaussianUncertainMean, GaussianUncertainStd, IT2FLS, InputVariable,
                        RuleBase, TrapezoidalIT2, grid_system, load_system, plot_sets,
                        plot_surface, triangular_it2)
from fahv.fuzzy import kernels as K
from rational_oracle import ExactReduction, system_firing
from test_fuzzy_rational_oracle import check_system

pyit2fls = pytest.importorskip("pyit2fls")


# --------------------------------------------------------------------------------------------
# Trapezoidal and triangular sets (MATLAB LowerScale / LowerLag)
# --------------------------------------------------------------------------------------------

def test_triangle_lower_scale_and_lag_convention():
    s = triangular_it2(5.0, 7.0, 9.0, lower_scale=0.8, lower_lag=0.3)
    assert s.lower_feet == pytest.approx((5.6, 8.4))
    # The lower MF is 0 up to where the upper MF equals the lag, then rises; it peaks at the scale.
    assert s.upper(5.6) == pytest.approx(0.3)
    assert s.lower(5.6) == 0.0 and s.lower(5.61) > 0.0
    assert s.lower(7.0) == pytest.approx(0.8) and s.upper(7.0) == 1.0
    assert s.upper(8.4) == pytest.approx(0.3) and s.lower(8.4) == 0.0
    x = np.linspace(4, 10, 601)
    assert np.all(s.lower(x) <= s.upper(x) + 1e-15)


def test_trapezoid_with_two_lags_matches_pyit2fls_shapes():
    s = TrapezoidalIT2(-1.0, 0.0, 1.0, 3.0, lower_scale=0.6, lower_lag=(0.1, 0.5))
    x = np.linspace(-2, 4, 1201)
    a_lo, d_lo = s.lower_feet
    assert (a_lo, d_lo) == pytest.approx((-0.9, 2.0))
    P = pyit2fls
    np.testing.assert_allclose(s.upper(x), P.trapezoid_mf(x, [-1.0, 0.0, 1.0, 3.0, 1.0]),
                               atol=1e-15)
    np.testing.assert_allclose(s.lower(x), P.trapezoid_mf(x, [a_lo, 0.0, 1.0, d_lo, 0.6]),
                               atol=1e-15)


def test_trapezoid_kernel_grades_equal_the_python_grades():
    sets = (TrapezoidalIT2(-1.0, 0.0, 0.0, 2.0, 0.9, 0.2, "t"),
            TrapezoidalIT2(0.0, 0.0, 1.0, 1.0, 1.0, 0.0, "box"),      # vertical sides
            GaussianUncertainStd(0.5, 0.3, 0.6, "g"))
    fls = IT2FLS((InputVariable("x", sets),), RuleBase.grid([3]))
    kinds, mf, _ = fls.packed()
    assert mf.shape == (1, 3, K.N_MF_PARAMS)
    g_lo = np.empty((1, 3))
    g_hi = np.empty((1, 3))
    for x in (-1.5, -1.0, -0.5, 0.0, 0.3, 1.0, 1.7, 2.0, 5.0):
        K.membership_grades(np.array([x]), kinds, mf, g_lo, g_hi)
        for j, s in enumerate(sets):
            assert g_lo[0, j] == pytest.approx(s.lower(x), abs=1e-15)
            assert g_hi[0, j] == pytest.approx(s.upper(x), abs=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    (dict(a=1.0, b=0.0, c=2.0, d=3.0), "a <= b <= c <= d"),
    (dict(a=0.0, b=0.0, c=0.0, d=0.0), "a < d"),
    (dict(a=0.0, b=1.0, c=2.0, d=3.0, lower_scale=0.0), r"lower_scale must be in \(0, 1\]"),
    (dict(a=0.0, b=1.0, c=2.0, d=3.0, lower_lag=1.0), r"lower_lag values must be in \[0, 1\)"),
    (dict(a=0.0, b=1.0, c=2.0, d=3.0, lower_lag=(0.1, 0.2, 0.3)), "one value or"),
    (dict(a=0.0, b=1.0, c=float("nan"), d=3.0), "c must be finite"),
])
def test_trapezoid_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrapezoidalIT2(**kwargs)


def _trap_system(rng):
    inputs = []
    for i in range(2):
        sets = []
        for j, c in enumerate((-1.0, 0.0, 1.0)):
            w = rng.uniform(0.6, 1.4)
            lag = (rng.uniform(0, 0.6), rng.uniform(0, 0.6))
            if rng.random() < 0.5:
                sets.append(triangular_it2(c - w, c, c + w, rng.uniform(0.3, 1.0), lag, f"t{j}"))
            else:
                sets.append(TrapezoidalIT2(c - w, c - 0.2, c + 0.2, c + w, rng.uniform(0.3, 1.0),
                                           lag, f"z{j}"))
        inputs.append(InputVariable(f"x{i}", tuple(sets)))
    return inputs


def _to_pyit2fls(fls, coef):
    """The same trapezoidal sets and first-order consequents as a PyIT2FLS IT2TSK."""
    P = pyit2fls
    domain = np.linspace(-3.0, 3.0, 3)
    sets = []
    for v in fls.inputs:
        row = []
        for s in v.sets:
            a_lo, d_lo = s.lower_feet
            row.append(P.IT2FS(domain, P.trapezoid_mf, [s.a, s.b, s.c, s.d, 1.0],
                               P.trapezoid_mf, [a_lo, s.b, s.c, d_lo, s.lower_scale]))
        sets.append(row)
    tsk = P.IT2TSK(P.product_t_norm, P.max_s_norm)
    for v in fls.inputs:
        tsk.add_input_variable(v.name)
    tsk.add_output_variable("y")
    for r, row in enumerate(fls.rules.antecedents):
        cons = {"const": float(coef[r, 0])}
        cons.update({v.name: float(coef[r, 1 + i]) for i, v in enumerate(fls.inputs)})
        tsk.add_rule([(v.name, sets[i][j]) for i, (v, j) in enumerate(zip(fls.inputs, row))],
                     [("y", cons)])
    return tsk


def test_first_order_tsk_with_trapezoids_matches_pyit2fls():
    rng = np.random.default_rng(11)
    n = 0
    for _ in range(8):
        inputs = _trap_system(rng)
        coef = rng.normal(size=(9, 3)) * 2.0
        fls = IT2FLS(tuple(inputs), RuleBase.grid([3, 3]), theta=coef, consequent="linear")
        tsk = _to_pyit2fls(fls, coef)
        for _ in range(15):
            x = rng.uniform(-1.3, 1.3, size=2)
            f_lo, f_hi = fls.firing(x)
            if f_lo.sum() == 0.0:
                continue         # PyIT2FLS divides by zero there; our fallback is documented
            ours = fls.evaluate(x)
            theirs = tsk.evaluate({"x0": float(x[0]), "x1": float(x[1])})["y"]
            # PyIT2FLS's EIASC stops with math.isclose (rel 1e-9).
            assert ours.y == pytest.approx(float(theirs), rel=1e-9, abs=1e-9)
            n += 1
    assert n > 60


def test_first_order_tsk_against_rational_oracle_and_regressor():
    rng = np.random.default_rng(5)
    inputs = _trap_system(rng)
    coef = rng.normal(size=(9, 3))
    fls = IT2FLS(tuple(inputs), RuleBase.grid([3, 3]), theta=coef, consequent="linear")
    kinds, mf, rules = fls.packed()
    for _ in range(30):
        x = rng.uniform(-1.2, 1.2, size=2)
        theta_x = coef[:, 0] + coef[:, 1:] @ x
        ref = ExactReduction(theta_x, *system_firing(x, kinds, mf, rules))
        out = fls.evaluate(x)
        tol = 1e-12 * float(ref.max_abs_theta)
        assert abs(out.y_l - float(ref.y_l)) <= tol and abs(out.y_r - float(ref.y_r)) <= tol
        check_system(kinds, mf, rules, x, theta_x)
        # y = sum_r phi_r (c_r0 + c_r x): the regressor of the coefficients is phi_r [1, x].
        assert out.y == pytest.approx(float(out.phi @ theta_x), abs=1e-12)
    # A batch gives the same as single rows (up to the rounding of the rule outputs c_r0 + c_r x,
    # which NumPy forms differently for a matrix and a vector).
    X = rng.uniform(-1.2, 1.2, size=(20, 2))
    batch = fls.evaluate(X)
    for b in range(20):
        assert batch.y[b] == pytest.approx(fls.evaluate(X[b]).y, rel=4e-16, abs=4e-16)


def test_linear_consequent_validation():
    fls = grid_system([(0, 1)], n_sets=2)
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        IT2FLS(fls.inputs, fls.rules, theta=np.zeros(2), consequent="linear")
    with pytest.raises(ValueError, match="allowed: constant, linear"):
        IT2FLS(fls.inputs, fls.rules, consequent="quadratic")
    lin = IT2FLS(fls.inputs, fls.rules, theta=[[1.0, 2.0], [0.0, -1.0]], consequent="linear")
    assert lin.rule_text(0) == "IF x1 is low THEN y = 1 + 2 x1"


# --------------------------------------------------------------------------------------------
# TOML
# --------------------------------------------------------------------------------------------

def _mixed_system():
    inputs = (
        InputVariable("V", (GaussianUncertainStd(7600.0, 300.0, 400.0, "low"),
                            GaussianUncertainMean(8000.0, 8200.0, 350.0, "mid"),
                            triangular_it2(8000.0, 9000.0, 9500.0, 0.7, (0.1, 0.3), "high")),
                      bounds=(7600.0, 9100.0)),
        InputVariable("alpha", (TrapezoidalIT2(-0.1, -0.05, 0.0, 0.02, 0.9, 0.2, "neg"),
                                GaussianUncertainStd(0.05, 0.01, 0.02, "pos"))),
    )
    rules = RuleBase.from_list([(0, 0), (1, 1), (2, 0), (2, 1)])
    return IT2FLS(inputs, rules, theta=[0.1, -2.5e-7, 1 / 3, 7e10], method="km")


def test_toml_round_trip_is_exact(tmp_path):
    fls = _mixed_system()
    path = tmp_path / "fls.toml"
    fls.to_toml(path)
    back = load_system(path)
    assert back.inputs == fls.inputs and back.rules == fls.rules and back.method == "km"
    assert np.array_equal(back.theta, fls.theta)
    x = np.array([[8100.0, -0.01], [9000.0, 0.04], [7000.0, 0.3]])
    a, b = fls.evaluate(x), back.evaluate(x)
    assert np.array_equal(a.y, b.y) and np.array_equal(a.phi, b.phi)
    lin = IT2FLS(fls.inputs, fls.rules, theta=np.arange(12.0).reshape(4, 3) / 7,
                 consequent="linear")
    back = IT2FLS.from_mapping(tomllib.loads(lin.to_toml()))
    assert back.consequent == "linear" and np.array_equal(back.theta, lin.theta)


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["system"].update(format="other"), "format must be 'fahv.fuzzy.IT2FLS'"),
    (lambda d: d["system"].update(colour="red"), r"unknown keys \['colour'\]"),
    (lambda d: d["inputs"][0]["sets"][0].update(kind="bell"), "kind must be one of"),
    (lambda d: d["inputs"][0]["sets"][0].pop("sigma_lo"), r"missing keys \['sigma_lo'\]"),
    (lambda d: d["inputs"][0]["sets"][2].update(lower_scale=2.0), r"inputs\[0\]\.sets\[2\]: "
                                                                   "lower_scale must be"),
    (lambda d: d["rules"].update(antecedents=[[0, 5]]), "rule 0 uses set 5"),
    (lambda d: d["rules"].update(theta=[1.0]), r"theta must have shape \(4,\)"),
    (lambda d: d["system"].update(method="fastest"), "unknown type-reduction method"),
])
def test_toml_errors_name_the_problem(tmp_path, edit, match):
    data = tomllib.loads(_mixed_system().to_toml())
    edit(data)
    with pytest.raises(ValueError, match=match):
        IT2FLS.from_mapping(data)


def test_toml_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[system]\nformat = 'fahv.fuzzy.IT2FLS'\n")
    with pytest.raises(ValueError, match="bad.toml"):
        load_system(bad)


# --------------------------------------------------------------------------------------------
# Plots
# --------------------------------------------------------------------------------------------

def test_plot_sets_draws_every_fou(tmp_path):
    import matplotlib.pyplot as plt
    fls = _mixed_system()
    ax = plot_sets(fls, "V")
    assert len(ax.collections) == 3                  # one FOU per set
    assert len(ax.lines) == 6                        # upper and lower MF per set
    upper = ax.lines[4].get_ydata()
    lower = ax.lines[5].get_ydata()
    assert np.all(lower <= upper + 1e-15) and upper.max() == pytest.approx(1.0, abs=3e-3)
    ax.figure.savefig(tmp_path / "sets.png")
    plt.close(ax.figure)
    with pytest.raises(ValueError, match="no input 'W'"):
        plot_sets(fls, "W")


def test_plot_surface_band_is_the_type_reduced_interval(tmp_path):
    import matplotlib.pyplot as plt
    fls = grid_system([(-1, 1), (-1, 1)], n_sets=3, theta=np.arange(9.0))
    ax = plot_surface(fls, inputs=["x1"], fixed={"x2": 0.25}, n=31)
    g = np.linspace(-1, 1, 31)
    out = fls.evaluate(np.column_stack([g, np.full(31, 0.25)]))
    np.testing.assert_allclose(ax.lines[0].get_ydata(), out.y)
    band = ax.collections[0].get_paths()[0].vertices
    assert band[:, 1].min() == pytest.approx(out.y_l.min()) and \
        band[:, 1].max() == pytest.approx(out.y_r.max())
    plt.close(ax.figure)
    ax3 = plot_surface(fls, n=11)
    assert ax3.name == "3d"
    ax3.figure.savefig(tmp_path / "surface.png")
    plt.close(ax3.figure)
    with pytest.raises(ValueError, match="one or two distinct inputs"):
        plot_surface(fls, inputs=[0, 0])
    assert matplotlib.get_backend().lower() == "agg"
