"""Several IT2 fuzzy systems that share their premises: one firing, several type reductions.

The paper's controller approximates F_V, F_gamma and F_alpha with three systems on the same premise
vector x = [V, alpha_hat] and the same sets; only the consequents theta_k differ. The firing
interval (the membership grades and the rule products, most of the cost of an evaluation) is the
same for all three, so it is computed once. Each result is bit-identical to
:func:`fahv.fuzzy.kernels.it2_output` on the same inputs: the same kernels run in the same order on
the same scratch rows.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fahv.fuzzy.kernels import (N_WORK_ROWS, _R_FH, _R_FL, _R_LS, _R_MERGE, _R_ODO, _R_ORDER,
                                _R_SA, _R_TS, _R_US, _firing_scaled_into, _order_for, _reduce,
                                _work_width)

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
    work : float64 (n,)
        Caller-owned scratch, ``n >= it2_work_size(kinds, rules)``.

    Returns
    -------
    (y_a, y_b, y_c) : floats
    """
    M = rules.shape[0]
    W = _work_width(kinds.shape[0], kinds.shape[1], M)
    w = work[:N_WORK_ROWS * W].reshape(N_WORK_ROWS, W)
    iw = w.view(np.int64)
    # the firing rows are read, never written, by the ordering and the reduction
    _firing_scaled_into(x, 0, kinds, mf, rules, w, _R_FL, _R_FH, iw, _R_ODO)
    te = _order_for(theta_a, method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
    y_a = _reduce(M, w, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA, iw, _R_ORDER, method, phi_a,
                  0, te)[0]
    te = _order_for(theta_b, method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
    y_b = _reduce(M, w, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA, iw, _R_ORDER, method, phi_b,
                  0, te)[0]
    te = _order_for(theta_c, method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
    y_c = _reduce(M, w, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA, iw, _R_ORDER, method, phi_c,
                  0, te)[0]
    return y_a, y_b, y_c
