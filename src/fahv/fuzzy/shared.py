"""Several IT2 fuzzy systems that share their premises: one firing, several type reductions.

The paper's controller approximates F_V, F_gamma and F_alpha with three systems on the same premise
vector x = [V, alpha_hat] and the same sets; only the consequents theta_k differ. The firing
interval (the membership grades and the rule products, most of the cost of an evaluation) is the
same for all three, so it is computed once (:func:`fahv.fuzzy.kernels.it2_fire`) and reduced
three times (:func:`fahv.fuzzy.kernels.it2_reduce_fired`). Each result is bit-identical to
:func:`fahv.fuzzy.kernels.it2_output` on the same inputs: the same kernels run in the same order on
the same scratch rows.
"""

from __future__ import annotations

from numba import njit

from fahv.fuzzy.kernels import it2_fire, it2_reduce_fired, it2_work_rows

__all__ = ["it2_output_shared3"]


@njit(cache=True, error_model="numpy")
def it2_output_shared3(x, kinds, mf, rules, theta_a, theta_b, theta_c, method, phi_a, phi_b,
                       phi_c, work):
    """Outputs (17) of three systems with the same premises and their own consequents.

    Parameters
    ----------
    x : float64 (p,)
        The common input vector.
    kinds, mf, rules : arrays
        The common packed rule base (:mod:`fahv.fuzzy.kernels`).
    theta_a, theta_b, theta_c : float64 (M,)
        Consequent centroids of the three systems.
    method : int
        One of the ``METHOD_*`` constants.
    phi_a, phi_b, phi_c : float64 (M,)
        Written with the regressors phi of (17).
    work : float64 array
        Caller-owned scratch: flat with at least ``it2_work_size(kinds, rules)`` words, or 2-D
        (:func:`fahv.fuzzy.kernels.it2_work`, :func:`fahv.fuzzy.kernels.it2_work_rows`).

    Returns
    -------
    (y_a, y_b, y_c) : floats
    """
    rows = it2_work_rows(kinds, rules, work)      # reshaped once for the four calls
    it2_fire(x, kinds, mf, rules, rows)
    y_a = it2_reduce_fired(kinds, rules, theta_a, method, phi_a, rows)[0]
    y_b = it2_reduce_fired(kinds, rules, theta_b, method, phi_b, rows)[0]
    y_c = it2_reduce_fired(kinds, rules, theta_c, method, phi_c, rows)[0]
    return y_a, y_b, y_c
