"""The closed loop composed of blocks and integrated by fixed-step RK4, as one compiled loop.

    references -> flight computer (controller) -> actuators -> plant (+ gust) -> sensors -> ...

The closed-loop state ``z`` is the concatenation of each block's state:

=================  ============================================================================
``z[0:11]``        plant (:data:`fahv.vehicle.eom.STATE_NAMES`)
``z[11:14]``       actuators (:data:`fahv.vehicle.actuators.ACTUATOR_STATE_NAMES`)
``z[14:20]``       sensor lags (:data:`fahv.vehicle.sensors.SENSOR_NAMES`)
``z[20:21]``       gust shaping filter
``z[21:25]``       reference prefilters (:data:`fahv.control.references.REFERENCE_STATE_NAMES`)
``z[25:]``         the controller's own state (its ``state_names``, then e.g. adaptive weights)
=================  ============================================================================

The flight computer is either **continuous** (the controller is evaluated at every RK4 stage and
its state integrated with the plant, the paper's setting) or **sampled** at ``sample_steps``
integration steps: at each sample it reads the sensors, computes its commands, advances its own
state by one RK4 step of the sample period with the measurements held, and the commands are held
(zero-order hold) until the next sample, or the one after with a computation delay.

The loop functions below are plain Python; :func:`compile_loop` compiles them for one controller
kernel, which is bound by name (not passed as an argument) so that numba can cache the result on
disk. The same compiled ``integrate`` serves one run and a batch: it releases the GIL, so a batch
runs its runs on a pool of threads, one per core (:func:`integrate_many`).
"""

from __future__ import annotations

import hashlib
import math
import types
from pathlib import Path

import numpy as np
from numba import njit

from fahv.compiled_cache import package_fingerprint
from fahv.control.references import (N_REFERENCES, R_HD, R_VD, reference_derivatives,
                                     reference_outputs)
from fahv.vehicle.actuators import actuator_derivatives, actuator_positions, AP_DE_RATE_MAX, \
    A_DE_RATE, AP_DE_DYNAMIC, AP_PHI_MIN, AP_PHI_MAX, AP_DE_MIN, AP_DE_MAX
from fahv.vehicle.disturbances import gust_derivatives, gust_velocity, GP_KIND, G_DRYDEN
from fahv.vehicle.envelope import envelope_check
from fahv.vehicle.eom import plant_rhs_gust
from fahv.vehicle.parameters import I_K_EC
from fahv.vehicle.sensors import (N_SENSORS, SP_DELAY_STEPS, finish_measurement, lagged_signals,
                                  sensor_lag_derivatives, true_signals)
from fahv.noise import counter_normal

__all__ = ["compile_loop", "integrate_many", "LOOP_DIAG_NAMES", "LOOP_PARAMETER_NAMES", "METRIC_NAMES",
           "Z_PLANT", "Z_ACT", "Z_SENS", "Z_GUST", "Z_REF", "Z_CTRL", "STATUS_OK",
           "STATUS_NONFINITE", "STATUS_ENVELOPE", "GUST_NOISE_CHANNEL"]

Z_PLANT, Z_ACT, Z_SENS, Z_GUST, Z_REF, Z_CTRL = 0, 11, 14, 20, 21, 25
N_PLANT = 11

#: Noise channel of the turbulence (the sensor channels are 0-3).
GUST_NOISE_CHANNEL = 4

# Loop diagnostics (one row per output sample); the controller's follow them.
LOOP_DIAG_NAMES = ("e_V", "e_h", "y_V", "y_h", "y_q", "y_hdot", "phi_cmd", "delta_e_cmd",
                   "phi", "delta_e", "delta_c", "sat_phi", "sat_delta_e", "rate_limit_delta_e",
                   "w_gust", "alpha_error", "gamma_error")
(D_E_V, D_E_H, D_Y_V, D_Y_H, D_Y_Q, D_Y_HDOT, D_PHI_CMD, D_DELTA_E_CMD, D_PHI, D_DELTA_E,
 D_DELTA_C, D_SAT_PHI, D_SAT_DELTA_E, D_RATE_LIMIT_DELTA_E, D_W_GUST, D_ALPHA_ERROR,
 D_GAMMA_ERROR) = range(17)
N_LOOP_DIAG = 17

LOOP_PARAMETER_NAMES = ("sampled", "sample_steps", "computation_delay", "t_settle",
                        "t_final_window", "hp_b0", "hp_b1", "hp_b2", "hp_a1", "hp_a2",
                        "i_alpha_hat", "i_gamma_hat", "n_work", "delay_capacity", "phi0",
                        "delta_e0", "ideal_sensors", "static_hardware")
(LP_SAMPLED, LP_SAMPLE_STEPS, LP_COMPUTATION_DELAY, LP_T_SETTLE, LP_T_FINAL_WINDOW,
 LP_HP_B0, LP_HP_B1, LP_HP_B2, LP_HP_A1, LP_HP_A2, LP_I_ALPHA_HAT, LP_I_GAMMA_HAT, LP_N_WORK,
 LP_DELAY_CAPACITY, LP_PHI0, LP_DELTA_E0, LP_IDEAL_SENSORS, LP_STATIC_HARDWARE) = range(18)
N_LOOP_PARAMETERS = 18

# Run measures accumulated in the compiled loop at the start of every step.
METRIC_NAMES = (
    "max_abs_e_V", "max_abs_e_V_settled", "sum_sq_e_V", "sum_sq_e_V_settled",
    "max_abs_e_h", "max_abs_e_h_settled", "sum_sq_e_h", "sum_sq_e_h_settled",
    "max_abs_alpha_error", "max_abs_alpha_error_settled",
    "max_abs_gamma_error", "max_abs_gamma_error_settled",
    "phi_min", "phi_max", "delta_e_min", "delta_e_max", "alpha_min", "alpha_max", "q_min", "q_max",
    "eta1_min", "eta1_max", "eta2_min", "eta2_max", "eta3_min", "eta3_max",
    "time_sat_phi", "time_sat_delta_e", "time_sat_phi_settled", "time_sat_delta_e_settled",
    "time_rate_limit_delta_e", "max_abs_delta_e_rate", "sum_sq_delta_e_rate_final",
    "sum_sq_q_hp_final", "n_steps", "n_steps_settled", "n_steps_final",
)
(M_MAX_ABS_E_V, M_MAX_ABS_E_V_SETTLED, M_SUM_SQ_E_V, M_SUM_SQ_E_V_SETTLED,
 M_MAX_ABS_E_H, M_MAX_ABS_E_H_SETTLED, M_SUM_SQ_E_H, M_SUM_SQ_E_H_SETTLED,
 M_MAX_ABS_ALPHA_ERROR, M_MAX_ABS_ALPHA_ERROR_SETTLED,
 M_MAX_ABS_GAMMA_ERROR, M_MAX_ABS_GAMMA_ERROR_SETTLED,
 M_PHI_MIN, M_PHI_MAX, M_DELTA_E_MIN, M_DELTA_E_MAX, M_ALPHA_MIN, M_ALPHA_MAX, M_Q_MIN, M_Q_MAX,
 M_ETA1_MIN, M_ETA1_MAX, M_ETA2_MIN, M_ETA2_MAX, M_ETA3_MIN, M_ETA3_MAX,
 M_TIME_SAT_PHI, M_TIME_SAT_DELTA_E, M_TIME_SAT_PHI_SETTLED, M_TIME_SAT_DELTA_E_SETTLED,
 M_TIME_RATE_LIMIT_DELTA_E, M_MAX_ABS_DELTA_E_RATE, M_SUM_SQ_DELTA_E_RATE_FINAL,
 M_SUM_SQ_Q_HP_FINAL, M_N_STEPS, M_N_STEPS_SETTLED, M_N_STEPS_FINAL) = range(37)
N_METRICS = 37

STATUS_OK, STATUS_NONFINITE, STATUS_ENVELOPE = 0, 1, 2


def controller_step(t, xc, y, r, pc, data, work, u, dxc, diag):
    """Placeholder: :func:`compile_loop` binds the controller kernel to this name."""
    raise NotImplementedError("compile the loop with compile_loop(controller)")


# ---------------------------------------------------------------------------------------------
# Small compiled pieces shared by every controller's loop
# ---------------------------------------------------------------------------------------------

@njit(cache=True)
def measure(truth, x_lag, ps, buf, step, sample, key, lagged, y):
    """Sensor outputs: lag (or buffered lag for delayed channels), bias, noise, quantisation."""
    lagged_signals(truth, x_lag, ps, lagged)
    cap = buf.shape[1] - 1
    for c in range(N_SENSORS):
        d = int(ps[c, SP_DELAY_STEPS])
        v = lagged[c]
        if d > 0:
            v = buf[c, (step - d) % cap] if step >= d else buf[c, cap]
        y[c] = finish_measurement(v, ps, c, key[0], key[1], sample)


@njit(cache=True)
def push_delay_buffer(truth, x_lag, ps, buf, step, lagged):
    """Store the lagged signals of integration step ``step`` for the delayed channels."""
    if buf.shape[1] <= 1:
        return
    lagged_signals(truth, x_lag, ps, lagged)
    cap = buf.shape[1] - 1
    for c in range(N_SENSORS):
        buf[c, step % cap] = lagged[c]
        if step == 0:
            buf[c, cap] = lagged[c]


@njit(cache=True)
def write_loop_diag(z, r, y, phi_cmd, delta_e_cmd, phi, delta_e, w, p_truth, pa, pl, diag):
    """The loop's diagnostics: truth tracking errors, measurements, commands, inputs, limits."""
    diag[D_E_V] = z[0] - r[R_VD]
    diag[D_E_H] = z[1] - r[R_HD]
    for c in range(D_Y_HDOT - D_Y_V + 1):     # V, h, q, hdot (alpha, gamma are truth already)
        diag[D_Y_V + c] = y[c]
    diag[D_PHI_CMD] = phi_cmd
    diag[D_DELTA_E_CMD] = delta_e_cmd
    diag[D_PHI] = phi
    diag[D_DELTA_E] = delta_e
    diag[D_DELTA_C] = p_truth[I_K_EC] * delta_e
    diag[D_SAT_PHI] = 1.0 if (phi_cmd < pa[AP_PHI_MIN] or phi_cmd > pa[AP_PHI_MAX]) else 0.0
    diag[D_SAT_DELTA_E] = 1.0 if (delta_e_cmd < pa[AP_DE_MIN]
                                  or delta_e_cmd > pa[AP_DE_MAX]) else 0.0
    limited = pa[AP_DE_DYNAMIC] > 0.5 and abs(z[Z_ACT + A_DE_RATE]) >= pa[AP_DE_RATE_MAX]
    diag[D_RATE_LIMIT_DELTA_E] = 1.0 if limited else 0.0
    diag[D_W_GUST] = w
    ia = int(pl[LP_I_ALPHA_HAT])
    ig = int(pl[LP_I_GAMMA_HAT])
    diag[D_ALPHA_ERROR] = z[3] - z[Z_CTRL + ia] if ia >= 0 else math.nan
    diag[D_GAMMA_ERROR] = z[2] - z[Z_CTRL + ig] if ig >= 0 else math.nan


@njit(cache=True)
def init_metrics(m, acc, q0, delta_e0):
    """Reset the measures; ``acc`` holds the high-pass filter state and the previous elevator."""
    for i in range(m.shape[0]):
        m[i] = 0.0
    for i in (M_PHI_MIN, M_DELTA_E_MIN, M_ALPHA_MIN, M_Q_MIN, M_ETA1_MIN, M_ETA2_MIN, M_ETA3_MIN):
        m[i] = np.inf
    for i in (M_PHI_MAX, M_DELTA_E_MAX, M_ALPHA_MAX, M_Q_MAX, M_ETA1_MAX, M_ETA2_MAX, M_ETA3_MAX):
        m[i] = -np.inf
    acc[0] = q0    # q(k-1)
    acc[1] = q0    # q(k-2)
    acc[2] = 0.0   # q_hp(k-1)
    acc[3] = 0.0   # q_hp(k-2)
    acc[4] = delta_e0


@njit(cache=True, inline="always")
def _minmax(m, i_min, i_max, v):
    if v < m[i_min]:
        m[i_min] = v
    if v > m[i_max]:
        m[i_max] = v


@njit(cache=True)
def accumulate(m, acc, t, z, diag, dt, pl):
    """Update the run measures with the state and diagnostics at the start of a step.

    The oscillation measure is the RMS over the final window of the pitch rate through a
    second-order Butterworth high-pass filter (coefficients in ``pl``); the elevator rate is the
    difference of the applied elevator between steps.
    """
    e_V = abs(diag[D_E_V])
    e_h = abs(diag[D_E_H])
    ea = abs(diag[D_ALPHA_ERROR])
    eg = abs(diag[D_GAMMA_ERROR])
    m[M_MAX_ABS_E_V] = max(m[M_MAX_ABS_E_V], e_V)
    m[M_MAX_ABS_E_H] = max(m[M_MAX_ABS_E_H], e_h)
    m[M_SUM_SQ_E_V] += e_V * e_V
    m[M_SUM_SQ_E_H] += e_h * e_h
    m[M_MAX_ABS_ALPHA_ERROR] = max(m[M_MAX_ABS_ALPHA_ERROR], ea)
    m[M_MAX_ABS_GAMMA_ERROR] = max(m[M_MAX_ABS_GAMMA_ERROR], eg)
    _minmax(m, M_PHI_MIN, M_PHI_MAX, diag[D_PHI])
    _minmax(m, M_DELTA_E_MIN, M_DELTA_E_MAX, diag[D_DELTA_E])
    _minmax(m, M_ALPHA_MIN, M_ALPHA_MAX, z[3])
    _minmax(m, M_Q_MIN, M_Q_MAX, z[4])
    _minmax(m, M_ETA1_MIN, M_ETA1_MAX, z[5])
    _minmax(m, M_ETA2_MIN, M_ETA2_MAX, z[7])
    _minmax(m, M_ETA3_MIN, M_ETA3_MAX, z[9])
    m[M_TIME_SAT_PHI] += dt * diag[D_SAT_PHI]
    m[M_TIME_SAT_DELTA_E] += dt * diag[D_SAT_DELTA_E]
    m[M_TIME_RATE_LIMIT_DELTA_E] += dt * diag[D_RATE_LIMIT_DELTA_E]
    m[M_N_STEPS] += 1.0
    rate = (diag[D_DELTA_E] - acc[4]) / dt
    acc[4] = diag[D_DELTA_E]
    m[M_MAX_ABS_DELTA_E_RATE] = max(m[M_MAX_ABS_DELTA_E_RATE], abs(rate))
    q = z[4]
    q_hp = (pl[LP_HP_B0] * q + pl[LP_HP_B1] * acc[0] + pl[LP_HP_B2] * acc[1]
            - pl[LP_HP_A1] * acc[2] - pl[LP_HP_A2] * acc[3])
    acc[1] = acc[0]
    acc[0] = q
    acc[3] = acc[2]
    acc[2] = q_hp
    if t >= pl[LP_T_SETTLE]:
        m[M_MAX_ABS_E_V_SETTLED] = max(m[M_MAX_ABS_E_V_SETTLED], e_V)
        m[M_MAX_ABS_E_H_SETTLED] = max(m[M_MAX_ABS_E_H_SETTLED], e_h)
        m[M_SUM_SQ_E_V_SETTLED] += e_V * e_V
        m[M_SUM_SQ_E_H_SETTLED] += e_h * e_h
        m[M_MAX_ABS_ALPHA_ERROR_SETTLED] = max(m[M_MAX_ABS_ALPHA_ERROR_SETTLED], ea)
        m[M_MAX_ABS_GAMMA_ERROR_SETTLED] = max(m[M_MAX_ABS_GAMMA_ERROR_SETTLED], eg)
        m[M_TIME_SAT_PHI_SETTLED] += dt * diag[D_SAT_PHI]
        m[M_TIME_SAT_DELTA_E_SETTLED] += dt * diag[D_SAT_DELTA_E]
        m[M_N_STEPS_SETTLED] += 1.0
    if t >= pl[LP_T_FINAL_WINDOW]:
        m[M_SUM_SQ_Q_HP_FINAL] += q_hp * q_hp
        m[M_SUM_SQ_DELTA_E_RATE_FINAL] += rate * rate
        m[M_N_STEPS_FINAL] += 1.0


@njit(cache=True)
def all_finite(v):
    """True when every element of ``v`` is finite."""
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def rk4_combine(z, k1, k2, k3, k4, h, out):
    """out = z + h/6 (k1 + 2 k2 + 2 k3 + k4)."""
    for i in range(z.shape[0]):
        out[i] = z[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def rk4_stage(z, k, h, out):
    """out = z + h k."""
    for i in range(z.shape[0]):
        out[i] = z[i] + h * k[i]


# ---------------------------------------------------------------------------------------------
# The loop, compiled per controller by compile_loop
# ---------------------------------------------------------------------------------------------

def closed_loop_rhs(t, z, step, blocks, ctrl, scratch, dz, diag, cdiag):
    """Closed-loop derivative ``dz``: references, sensors, flight computer, actuators, plant.

    ``step`` is the integration step the stage belongs to (it keys the noise samples and the
    sensor delays). Writes the loop diagnostics into ``diag`` and the controller's into ``cdiag``
    when they are not empty (only at the first stage of a step).
    """
    p_truth, ps, pa, pg, pr, pl, key = blocks
    pc, data = ctrl
    work, y, r, u, u_hold, u_prev, buf, truth, lagged, xi = scratch
    x = z[Z_PLANT:Z_ACT]
    reference_outputs(t, z[Z_REF:Z_CTRL], pr, r)
    reference_derivatives(t, z[Z_REF:Z_CTRL], pr, dz[Z_REF:Z_CTRL])
    # ideal sensors and static hardware skip their blocks (their derivatives stay zero)
    ideal_sensors = pl[LP_IDEAL_SENSORS] > 0.5
    sampled = pl[LP_SAMPLED] > 0.5
    if ideal_sensors and not sampled:
        true_signals(x, y)
    else:
        true_signals(x, truth)
        if not ideal_sensors:
            sensor_lag_derivatives(truth, z[Z_SENS:Z_GUST], ps, dz[Z_SENS:Z_GUST])
    if sampled:
        phi_cmd = u_hold[0]
        delta_e_cmd = u_hold[1]
        for i in range(Z_CTRL, z.shape[0]):
            dz[i] = 0.0
    else:
        if not ideal_sensors:
            measure(truth, z[Z_SENS:Z_GUST], ps, buf, step, step, key, lagged, y)
        controller_step(t, z[Z_CTRL:], y, r, pc, data, work, u, dz[Z_CTRL:], cdiag)
        phi_cmd = u[0]
        delta_e_cmd = u[1]
    phi, delta_e = actuator_positions(z[Z_ACT:Z_SENS], phi_cmd, delta_e_cmd, pa)
    w = 0.0
    if pl[LP_STATIC_HARDWARE] < 0.5:
        actuator_derivatives(z[Z_ACT:Z_SENS], phi_cmd, delta_e_cmd, pa, dz[Z_ACT:Z_SENS])
        w = gust_velocity(t, z[Z_GUST:Z_REF], pg)
        gust_derivatives(x[0], z[Z_GUST:Z_REF], pg, xi[0], dz[Z_GUST:Z_REF])
    plant_rhs_gust(x, phi, delta_e, w / x[0], p_truth, dz[Z_PLANT:Z_ACT])
    if diag.shape[0] > 0:
        write_loop_diag(z, r, y, phi_cmd, delta_e_cmd, phi, delta_e, w, p_truth, pa, pl, diag)


def flight_computer_sample(t, z, step, sample, Ts, blocks, ctrl, scratch, cdiag, kc, xs):
    """One sample of a sampled flight computer at time ``t`` (integration step ``step``).

    Reads the sensors, computes the commands from the controller state, advances that state by one
    RK4 step of the sample period ``Ts`` with the measurements and references held, and updates the
    held commands (zero-order hold, with an optional one-sample computation delay).
    """
    p_truth, ps, pa, pg, pr, pl, key = blocks
    pc, data = ctrl
    work, y, r, u, u_hold, u_prev, buf, truth, lagged, xi = scratch
    xc = z[Z_CTRL:]
    k1, k2, k3, k4 = kc
    nodiag = cdiag[:0]
    reference_outputs(t, z[Z_REF:Z_CTRL], pr, r)
    true_signals(z[Z_PLANT:Z_ACT], truth)
    measure(truth, z[Z_SENS:Z_GUST], ps, buf, step, sample, key, lagged, y)
    controller_step(t, xc, y, r, pc, data, work, u, k1, cdiag)
    if pl[LP_COMPUTATION_DELAY] > 0.5:
        u_hold[0] = u_prev[0]
        u_hold[1] = u_prev[1]
        u_prev[0] = u[0]
        u_prev[1] = u[1]
    else:
        u_hold[0] = u[0]
        u_hold[1] = u[1]
    rk4_stage(xc, k1, 0.5 * Ts, xs)
    controller_step(t + 0.5 * Ts, xs, y, r, pc, data, work, u, k2, nodiag)
    rk4_stage(xc, k2, 0.5 * Ts, xs)
    controller_step(t + 0.5 * Ts, xs, y, r, pc, data, work, u, k3, nodiag)
    rk4_stage(xc, k3, Ts, xs)
    controller_step(t + Ts, xs, y, r, pc, data, work, u, k4, nodiag)
    rk4_combine(xc, k1, k2, k3, k4, Ts, xs)
    for i in range(xc.shape[0]):
        xc[i] = xs[i]


def integrate(z, dt, n_steps, decim, blocks, ctrl, env, out_t, out_z, out_d, sel, metrics):
    """Fixed-step classical RK4 of the closed loop from t = 0, in place on ``z``.

    Parameters
    ----------
    z : ndarray
        Initial closed-loop state; holds the last finite in-envelope state on return.
    dt : float
        Integration step, s.
    n_steps : int
        Number of steps.
    decim : int
        Store one output sample every ``decim`` steps (and the first and the last).
    blocks : tuple
        ``(p_truth, sensor, actuator, gust, reference, loop parameters, noise key)``.
    ctrl : tuple
        ``(pc, data)`` of the controller kernel.
    env : ndarray
        Envelope array.
    out_t, out_z, out_d : ndarray
        Outputs: time, the states ``sel`` and the loop + controller diagnostics.
    sel : ndarray of int
        State indices stored in ``out_z``.
    metrics : ndarray (N_METRICS,)
        Run measures.

    Returns
    -------
    (status, steps_done, n_out, envelope_code)
    """
    p_truth, ps, pa, pg, pr, pl, key = blocks
    n = z.shape[0]
    n_ctrl = n - Z_CTRL
    k1 = np.zeros(n)   # zeros: the skipped blocks of ideal hardware never write theirs
    k2 = np.zeros(n)
    k3 = np.zeros(n)
    k4 = np.zeros(n)
    zt = np.empty(n)
    kc = (np.empty(n_ctrl), np.empty(n_ctrl), np.empty(n_ctrl), np.empty(n_ctrl))
    xs = np.empty(n_ctrl)
    u0 = np.array([pl[LP_PHI0], pl[LP_DELTA_E0]])
    scratch = (np.zeros(int(pl[LP_N_WORK])), np.zeros(N_SENSORS), np.zeros(N_REFERENCES),
               u0.copy(), u0.copy(), u0.copy(),
               np.zeros((N_SENSORS, int(pl[LP_DELAY_CAPACITY]) + 1)), np.zeros(N_SENSORS),
               np.zeros(N_SENSORS), np.zeros(1))
    xi = scratch[9]
    buf = scratch[6]
    diag = np.zeros(out_d.shape[1])
    dg = diag[:N_LOOP_DIAG]
    cdiag = diag[N_LOOP_DIAG:]
    nodiag = diag[:0]
    acc = np.zeros(5)
    init_metrics(metrics, acc, z[4], pl[LP_DELTA_E0])
    sampled = pl[LP_SAMPLED] > 0.5
    m = int(pl[LP_SAMPLE_STEPS])
    Ts = m * dt
    dryden = int(pg[GP_KIND]) == G_DRYDEN
    sq_dt = math.sqrt(dt)
    n_out = 0
    half = 0.5 * dt
    for step in range(n_steps + 1):
        t = step * dt
        true_signals(z[Z_PLANT:Z_ACT], scratch[7])
        push_delay_buffer(scratch[7], z[Z_SENS:Z_GUST], ps, buf, step, scratch[8])
        if sampled and step % m == 0:
            flight_computer_sample(t, z, step, step // m, Ts, blocks, ctrl, scratch, cdiag, kc,
                                   xs)
        if dryden:
            xi[0] = counter_normal(key[0], key[1], GUST_NOISE_CHANNEL, step) / sq_dt
        closed_loop_rhs(t, z, step, blocks, ctrl, scratch, k1, dg, cdiag)
        code = envelope_check(z[0:N_PLANT], env)
        # the observer errors are NaN for a controller without estimates: not a failure
        finite = all_finite(k1) and all_finite(dg[:D_ALPHA_ERROR]) and all_finite(cdiag)
        if step % decim == 0 or step == n_steps or code != 0 or not finite:
            if n_out < out_t.shape[0]:
                out_t[n_out] = t
                for j in range(sel.shape[0]):
                    out_z[n_out, j] = z[sel[j]]
                for j in range(diag.shape[0]):
                    out_d[n_out, j] = diag[j]
                n_out += 1
        if not finite:
            return STATUS_NONFINITE, step, n_out, 0
        if code != 0:
            return (STATUS_ENVELOPE if code > 0 else STATUS_NONFINITE), step, n_out, code
        if step == n_steps:
            break
        accumulate(metrics, acc, t, z, dg, dt, pl)
        rk4_stage(z, k1, half, zt)
        closed_loop_rhs(t + half, zt, step, blocks, ctrl, scratch, k2, nodiag, nodiag)
        rk4_stage(z, k2, half, zt)
        closed_loop_rhs(t + half, zt, step, blocks, ctrl, scratch, k3, nodiag, nodiag)
        rk4_stage(z, k3, dt, zt)
        closed_loop_rhs(t + dt, zt, step, blocks, ctrl, scratch, k4, nodiag, nodiag)
        rk4_combine(z, k1, k2, k3, k4, dt, zt)
        if not all_finite(zt):
            return STATUS_NONFINITE, step + 1, n_out, 0
        for i in range(n):
            z[i] = zt[i]
    return STATUS_OK, n_steps, n_out, 0


# ---------------------------------------------------------------------------------------------
# Compilation per controller
# ---------------------------------------------------------------------------------------------

class CompiledLoop(types.SimpleNamespace):
    """The compiled ``integrate`` (and its right-hand side ``rhs``) of one controller kernel."""


def _rebind(fn, tag: str, **names):
    """A copy of ``fn`` whose global ``names`` are rebound, under a qualname unique to ``tag``."""
    g = dict(fn.__globals__)
    g.update(names)
    f = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    f.__qualname__ = f"{fn.__qualname__}__{tag}"
    f.__module__ = fn.__module__
    f.__doc__ = fn.__doc__
    return f


def _kernel_tag(kernel) -> tuple[str, bool]:
    """A name unique to the kernel and its source, and whether the result may be cached on disk."""
    py = kernel.py_func
    name = f"{py.__module__}.{py.__name__}".replace(".", "_").replace("<", "").replace(">", "")
    try:
        src = Path(py.__code__.co_filename)
        text = src.read_bytes()
    except OSError:
        return name, False
    cacheable = src.suffix == ".py" and py.__module__ != "__main__"
    h = hashlib.sha1(text + package_fingerprint().encode()).hexdigest()[:10]
    return f"{name}_{h}", cacheable


_COMPILED: dict = {}


def compile_loop(kernel) -> CompiledLoop:
    """``integrate`` compiled for the controller ``kernel``.

    The kernel is bound to the name ``controller_step`` of the loop functions, so the compiled loop
    calls it directly (and numba inlines and caches it). Kernels defined in a file are cached on
    disk; kernels from ``__main__`` or a notebook are compiled once per process.
    """
    if kernel in _COMPILED:
        return _COMPILED[kernel]
    tag, cache = _kernel_tag(kernel)
    rhs = njit(cache=cache, inline="always")(_rebind(closed_loop_rhs, tag, controller_step=kernel))
    sample = njit(cache=cache)(_rebind(flight_computer_sample, tag, controller_step=kernel))
    one = njit(cache=cache, nogil=True)(_rebind(integrate, tag, closed_loop_rhs=rhs,
                                                flight_computer_sample=sample))
    compiled = CompiledLoop(integrate=one, rhs=rhs, tag=tag)
    _COMPILED[kernel] = compiled
    return compiled


def integrate_many(loop: CompiledLoop, runs: list, dt: float, n_steps: int, decim: int,
                   diag_sel: np.ndarray, n_out: int, threads: int | None = None) -> dict:
    """Integrate several prepared runs of one compiled loop on a pool of threads.

    Each run is the single-run ``integrate`` (which releases the GIL) on its own arrays, so the
    results do not depend on the number of threads or the order of completion.

    Parameters
    ----------
    loop : CompiledLoop
        The compiled loop shared by the runs.
    runs : list of PreparedRun
        The runs (same controller kernel).
    dt, n_steps, decim : float, int, int
        Step, number of steps and output decimation.
    diag_sel : ndarray of int
        Diagnostic channels kept per run.
    n_out : int
        Rows of the kept outputs.
    threads : int, optional
        Pool size (default: the number of cores).

    Returns
    -------
    dict
        ``trace_t`` (R, n_out), ``trace`` (R, n_out, len(diag_sel)), ``metrics`` (R, N_METRICS),
        ``status``, ``steps``, ``env_code`` (R,) and ``z_final`` (R, n).
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    R = len(runs)
    out = {"trace_t": np.full((R, n_out), np.nan),
           "trace": np.full((R, n_out, diag_sel.size), np.nan),
           "metrics": np.zeros((R, N_METRICS)), "status": np.zeros(R, dtype=np.int64),
           "steps": np.zeros(R, dtype=np.int64), "env_code": np.zeros(R, dtype=np.int64),
           "z_final": np.zeros((R, runs[0].z0.size))}
    no_states = np.empty(0, dtype=np.int64)

    def one(k):
        run = runs[k]
        z = run.z0.copy()
        ot = np.full(n_out, np.nan)
        od = np.full((n_out, len(run.diag_columns)), np.nan)
        st, nd, n_written, code = loop.integrate(
            z, dt, n_steps, decim, run.all_blocks, run.ctrl, run.env, ot,
            np.empty((n_out, 0)), od, no_states, out["metrics"][k])
        out["trace_t"][k, :n_written] = ot[:n_written]
        out["trace"][k, :n_written] = od[:n_written][:, diag_sel]
        out["status"][k], out["steps"][k], out["env_code"][k] = st, nd, code
        out["z_final"][k] = z

    workers = threads or os.cpu_count() or 1
    if workers == 1 or R == 1:
        for k in range(R):
            one(k)
    else:
        with ThreadPoolExecutor(max_workers=min(workers, R)) as pool:
            list(pool.map(one, range(R)))
    return out
