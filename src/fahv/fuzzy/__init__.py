"""Interval type-2 fuzzy logic systems (SPEC section 3, paper section IV).

The approximators of the controller: Gaussian IT2 sets with uncertain standard deviation or mean,
grid or explicit rule bases, product t-norm firing intervals and centre-of-sets type reduction, with
output ``y = theta^T phi(x)`` of equation (17) and the regressor ``phi`` the adaptive laws use.

Python API (this module)::

    from fahv.fuzzy import grid_system
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3,
                      names=["V", "alpha", "gamma"])
    out = fls.evaluate([8000.0, 0.02, 0.0], theta=theta)      # out.y, out.y_l, out.y_r, out.phi
    kinds, mf, rules = fls.packed()                          # arrays for the compiled kernels

Compiled kernels for numba code: :mod:`fahv.fuzzy.kernels` (``it2_output``, ``it2_full``,
``it2_output_batch``, ``it2_full_batch``, ``type_reduce``, ``firing_interval`` ...).
"""

from fahv.fuzzy import kernels
from fahv.fuzzy.sets import GaussianUncertainMean, GaussianUncertainStd, IT2Set
from fahv.fuzzy.system import (
    IT2FLS,
    METHOD_NAMES,
    InputVariable,
    IT2Output,
    PackedSystem,
    RuleBase,
    WuMendelBounds,
    default_set_names,
    grid_system,
    method_code,
    pack_system,
    type_reduce,
    wu_mendel_bounds,
)

__all__ = [
    "kernels", "GaussianUncertainStd", "GaussianUncertainMean", "IT2Set", "InputVariable",
    "RuleBase", "IT2FLS", "IT2Output", "PackedSystem", "WuMendelBounds", "METHOD_NAMES",
    "method_code", "grid_system", "pack_system", "type_reduce", "wu_mendel_bounds",
    "default_set_names",
]
