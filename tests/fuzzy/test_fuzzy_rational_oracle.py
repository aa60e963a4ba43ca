"""Every exact-family method against the exact rational oracle (property-based).

Tolerance 1e-12 of max|theta| for y, y_l, y_r; phi at the switch points the kernel reports must be
the exact phi at those switch points to 1e-12, and their values must be optimal to the same
tolerance (so where the switch point is unique, phi is the exact phi).

The default run is short; ``--run-slow`` runs more than 100 000 cases and prints the largest
error of each method as a fraction of max|theta|.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from fahv.fuzzy import kernels as K
from fahv.fuzzy.system import method_code
from rational_oracle import ExactReduction, system_firing

EXACT = ("exact", "km", "ekm", "eiasc")
TOL = 1e-12
# The results are doubles: below the smallest subnormal spacing nothing can be resolved (this only
# matters when max|theta| is itself subnormal).
FLOOR = 4 * 5e-324
N_FIRING = {"default": 400, "slow": 100_000}
N_SYSTEM = {"default": 120, "slow": 10_000}

# Largest error seen per method and quantity, as a fraction of max|theta| (printed in slow mode;
# cases with a subnormal max|theta| are checked against FLOOR only and not recorded).
WORST: dict = {}


def _record(method, what, err):
    key = (method, what)
    WORST[key] = max(WORST.get(key, 0.0), err)


def check_against_oracle(theta, f_lo, f_hi, ref=None):
    """Run every exact method on (theta, f_lo, f_hi) and compare with the rational oracle."""
    theta = np.asarray(theta, float)
    f_lo = np.asarray(f_lo, float)
    f_hi = np.asarray(f_hi, float)
    ref = ExactReduction(theta, f_lo, f_hi) if ref is None else ref
    scale = float(ref.max_abs_theta)
    tol = TOL * scale + FLOOR
    Yl, Yr = ref.y_l, ref.y_r
    for method in EXACT:
        phi = np.empty(theta.size)
        y, yl, yr, kl, kr = K.type_reduce(theta, f_lo, f_hi, method_code(method), phi)
        _compare(method, ref, Yl, Yr, tol, scale, y, yl, yr, kl, kr, phi)


def _compare(method, ref, Yl, Yr, tol, scale, y, yl, yr, kl, kr, phi):
    from fractions import Fraction
    e_l = abs(Fraction(yl) - Yl)
    e_r = abs(Fraction(yr) - Yr)
    e_y = abs(Fraction(y) - (Yl + Yr) / 2)
    # The value at the reported switch points must be optimal too.
    e_kl = abs(ref.value(int(kl), True) - Yl)
    e_kr = abs(ref.value(int(kr), False) - Yr)
    ex_phi = ref.phi(int(kl), int(kr))
    e_phi = max(abs(Fraction(float(a)) - b) for a, b in zip(phi, ex_phi))
    if scale > 1e-290:      # (for subnormal theta only the absolute FLOOR is meaningful)
        for what, e in (("y_l", e_l), ("y_r", e_r), ("y", e_y), ("switch", max(e_kl, e_kr))):
            _record(method, what, float(e / Fraction(scale)))
    _record(method, "phi", float(e_phi))
    assert e_l <= tol, (method, "y_l", yl, float(Yl))
    assert e_r <= tol, (method, "y_r", yr, float(Yr))
    assert e_y <= tol, (method, "y", y, float((Yl + Yr) / 2))
    assert e_kl <= tol and e_kr <= tol, (method, "switch points", kl, kr)
    assert e_phi <= TOL, (method, "phi", float(e_phi))


# --------------------------------------------------------------------------------------------
# Strategies
# --------------------------------------------------------------------------------------------

_ties = st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 3.0])
_unit = st.floats(-1.0, 1.0, allow_nan=False)
_subnormal = st.floats(5e-324, 2.2e-308)


@st.composite
def consequents(draw, M):
    """Ties and plateaus (values one ulp apart), negatives, huge and tiny magnitudes."""
    kind = draw(st.sampled_from(["mixed", "ties", "ulp", "spread"]))
    if kind == "ties":
        base = [draw(_ties) for _ in range(M)]
    elif kind == "ulp":
        b = draw(_unit)
        base = [float(np.nextafter(b, np.inf) if draw(st.booleans()) else b) for _ in range(M)]
    elif kind == "spread":
        base = [draw(st.floats(-1.0, 1.0)) * 10.0 ** draw(st.integers(-30, 0)) for _ in range(M)]
    else:
        base = [draw(st.one_of(_ties, _unit)) for _ in range(M)]
    mag = draw(st.sampled_from([0, 0, 0, 1, 3, -200, 200, -300, 300, -100]))
    return np.array(base) * 10.0 ** mag


@st.composite
def firing_spread(draw, M):
    """Upper firing spread over 1e-300..1 (zeros too); lower firing 0, subnormal, tiny or equal."""
    f_hi = []
    for _ in range(M):
        c = draw(st.integers(0, 9))
        if c == 0:
            f_hi.append(0.0)
        elif c == 1:
            f_hi.append(1.0)
        elif c == 2:
            f_hi.append(draw(_subnormal))
        else:
            f_hi.append(10.0 ** -draw(st.floats(0.0, 300.0)))
    f_lo = []
    for h in f_hi:
        c = draw(st.integers(0, 7))
        if c == 0 or h == 0.0:
            f_lo.append(0.0)
        elif c == 1:
            f_lo.append(h)
        elif c == 2:
            f_lo.append(min(h, draw(_subnormal)))
        elif c == 3:
            f_lo.append(h * 10.0 ** -draw(st.floats(0.0, 320.0)))
        else:
            f_lo.append(h * draw(st.floats(0.0, 1.0)))
    return np.array(f_lo), np.array(f_hi)


@st.composite
def firing_cases(draw):
    M = draw(st.integers(1, 12))
    theta = draw(consequents(M))
    f_lo, f_hi = draw(firing_spread(M))
    return theta, np.minimum(f_lo, f_hi), f_hi


@st.composite
def systems(draw):
    """Random packed systems (all set kinds; grid or explicit rules) and an input, often far out."""
    p = draw(st.integers(1, 3))
    n = [draw(st.integers(1, 3)) for _ in range(p)]
    nmax = max(n)
    kinds = np.full((p, nmax), K.KIND_NONE, np.int64)
    mf = np.zeros((p, nmax, K.N_MF_PARAMS))
    mf[:, :, 2:4] = 1.0
    spans = []
    for i in range(p):
        for j in range(n[i]):
            c = draw(st.floats(-2.0, 2.0))
            kind = draw(st.sampled_from([0, 0, 1, 2]))
            if kind == 0:
                s_hi = draw(st.floats(0.2, 1.5))
                s_lo = s_hi * draw(st.floats(0.2, 1.0))
                mf[i, j, :4] = [c, c, s_lo, s_hi]
                spans.append(s_hi)
            elif kind == 1:
                c2 = c + draw(st.floats(0.0, 1.0))
                s = draw(st.floats(0.2, 1.5))
                mf[i, j, :4] = [c, c2, s, s]
                spans.append(s)
            else:
                a = c - draw(st.floats(0.1, 2.0))
                b = c + draw(st.sampled_from([0.0, 0.3]))
                d = b + draw(st.floats(0.1, 2.0))
                lag_l, lag_r = draw(st.floats(0.0, 0.9)), draw(st.floats(0.0, 0.9))
                h = draw(st.floats(0.1, 1.0))
                mf[i, j, :7] = [a, c, b, d, a + lag_l * (c - a), d - lag_r * (d - b), h]
                spans.append(d - a)
            kinds[i, j] = kind
    grid = np.array(list(itertools.product(*(range(v) for v in n))), np.int64).reshape(-1, p)
    if draw(st.booleans()) and grid.shape[0] > 1:
        keep = [draw(st.booleans()) for _ in range(grid.shape[0])]
        keep[draw(st.integers(0, grid.shape[0] - 1))] = True
        rules = np.ascontiguousarray(grid[np.array(keep)][::-1])
    else:
        rules = grid
    M = rules.shape[0]
    # Inputs inside the sets or up to about ten set widths outside.
    far = draw(st.sampled_from([0.0, 0.0, 3.0, 6.0, 10.0]))
    width = float(np.mean(spans))
    x = np.array([draw(st.floats(-2.5, 2.5)) + far * width * draw(st.sampled_from([-1, 1]))
                  for _ in range(p)])
    theta = draw(consequents(M))
    return kinds, mf, rules, x, theta


def check_system(kinds, mf, rules, x, theta):
    f_lo, f_hi = system_firing(x, kinds, mf, rules)
    ref = ExactReduction(theta, f_lo, f_hi)
    scale = float(ref.max_abs_theta)
    tol = TOL * scale + FLOOR
    work = np.empty(K.it2_work_size(kinds, rules))
    for method in EXACT:
        phi = np.empty(theta.size)
        y, yl, yr, kl, kr = K.it2_full(x, kinds, mf, rules, theta, method_code(method), phi, work)
        _compare(method, ref, ref.y_l, ref.y_r, tol, scale, y, yl, yr, kl, kr, phi)


# --------------------------------------------------------------------------------------------
# Reproducers of the four defects of the issue, then the properties
# --------------------------------------------------------------------------------------------

def test_km_and_ekm_do_not_stop_on_a_plateau():
    check_against_oracle([0, 0.8083884767398151, 5], [1e-30] * 3, [1e-20, 0.31543249869365697, 1.0])
    check_against_oracle([-1.27, 3.65, 1.21, 2.4], [1e-45, 1e-16, 1e-37, 1e-30],
                         [1e-16, 1e-7, 1, 1e-21])


def test_grid_far_outside_matches_oracle():
    from fahv.fuzzy import grid_system
    fls = grid_system([(-1, 1)] * 2, n_sets=3)
    kinds, mf, rules = fls.packed()
    rng = np.random.default_rng(3)
    for _ in range(20):
        check_system(kinds, mf, rules, np.array([-10.19, -10.95]), rng.normal(size=9) * 3)


def test_explicit_rules_far_outside_keep_their_interval():
    """3 sets, 2 used, x = -40: the lower firing is tiny but not 0, so [y_l, y_r] stays wide."""
    from fahv.fuzzy import GaussianUncertainStd, InputVariable, IT2FLS, RuleBase
    sets = tuple(GaussianUncertainStd(c, 0.46, 0.5, n) for c, n in ((-1, "a"), (0, "b"), (1, "c")))
    fls = IT2FLS((InputVariable("u", sets),), RuleBase.from_list([(1,), (2,)]), theta=[0.0, 1.0])
    kinds, mf, rules = fls.packed()
    x = np.array([-40.0])
    ref = ExactReduction([0.0, 1.0], *system_firing(x, kinds, mf, rules))
    assert ref.y_r - ref.y_l > 0.99                       # the exact interval is wide
    out = fls.evaluate(x)
    assert out.y_r - out.y_l == pytest.approx(float(ref.y_r - ref.y_l), abs=1e-12)
    check_system(kinds, mf, rules, x, np.array([0.0, 1.0]))


def test_exact_with_tiny_consequents():
    check_against_oracle([4.85e-201, -2.1e-200], [0.3, 1e-120], [0.9, 1.0])
    check_against_oracle([1e-200, -3e-201, 2e-202], [1e-150, 0.2, 1e-90], [1.0, 0.3, 0.5])


def test_subnormal_lower_firing_keeps_its_precision():
    check_against_oracle([0.1], [3.8e-314], [0.285])
    check_against_oracle([0.1, 0.7, -0.4], [3.8e-314, 1e-320, 2e-310], [0.285, 1e-310, 1.0])


def _mode(request):
    return "slow" if request.config.getoption("--run-slow") else "default"


def _run_firing(n):
    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(firing_cases())
    def inner(case):
        check_against_oracle(*case)
    inner()


def _run_systems(n):
    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(systems())
    def inner(case):
        check_system(*case)
    inner()


def _report(title):
    print(f"\n{title}: largest error / max|theta| (phi: absolute)")
    for method in EXACT:
        parts = [f"{what} {WORST.get((method, what), 0.0):.1e}"
                 for what in ("y", "y_l", "y_r", "switch", "phi")]
        print(f"  {method:6s} " + ", ".join(parts))


def test_firing_cases_against_rational_oracle():
    WORST.clear()
    _run_firing(N_FIRING["default"])


def test_systems_against_rational_oracle():
    WORST.clear()
    _run_systems(N_SYSTEM["default"])


@pytest.mark.slow
def test_oracle_long_study():
    """More than 100 000 cases: firing cases and whole systems (run with --run-slow -s)."""
    WORST.clear()
    _run_firing(N_FIRING["slow"])
    _run_systems(N_SYSTEM["slow"])
    _report(f"{N_FIRING['slow']} firing cases + {N_SYSTEM['slow']} systems")
    assert math.isfinite(max(WORST.values()))
