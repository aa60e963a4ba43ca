"""Interval type-2 fuzzy logic systems (paper section IV).

The approximators of the controller and a general IT2 library: Gaussian (uncertain standard
deviation or mean) and trapezoidal/triangular IT2 sets, grid or explicit rule bases, constant or
linear (first-order TSK) consequents, product t-norm firing intervals and centre-of-sets type
reduction, with output ``y = theta^T phi(x)`` of equation (17) and the regressor ``phi`` the
adaptive laws use.

Python API (this module)::

    from fahv.fuzzy import grid_system
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3,
                      names=["V", "alpha", "gamma"])
    out = fls.evaluate([8000.0, 0.02, 0.0], theta=theta)      # out.y, out.y_l, out.y_r, out.phi
    kinds, mf, rules = fls.packed()                          # arrays for the compiled kernels
    fls.to_toml("approximator.toml"); load_system("approximator.toml")
    plot_sets(fls, "V"); plot_surface(fls, inputs=["V", "alpha"])

Compiled kernels for numba code: :mod:`fahv.fuzzy.kernels` (``it2_output``, ``it2_full``,
``it2_work_size``, ``it2_output_batch``, ``it2_full_batch``, ``type_reduce`` ...).
"""

from fahv.fuzzy import kernels
from fahv.fuzzy.plotting import plot_sets, plot_surface
from fahv.fuzzy.sets import (GaussianUncertainMean, GaussianUncertainStd, IT2Set, TrapezoidalIT2,
                             triangular_it2)
from fahv.fuzzy.system import (
    CONSEQUENTS,
    IT2FLS,
    METHOD_NAMES,
    InputVariable,
    IT2Output,
    PackedSystem,
    RuleBase,
    WuMendelBounds,
    default_set_names,
    grid_system,
    load_system,
    method_code,
    pack_system,
    type_reduce,
    wu_mendel_bounds,
)

__all__ = [
    "kernels", "GaussianUncertainStd", "GaussianUncertainMean", "TrapezoidalIT2",
    "triangular_it2", "IT2Set", "InputVariable", "RuleBase", "IT2FLS", "IT2Output",
    "PackedSystem", "WuMendelBounds", "METHOD_NAMES", "CONSEQUENTS", "method_code", "grid_system",
    "pack_system", "type_reduce", "wu_mendel_bounds", "default_set_names", "load_system",
    "plot_sets", "plot_surface",
]
