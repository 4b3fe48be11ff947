"""One step of the compiled Radau IIA (order 5) on the driveline's compiled model.

The method and its step-size, Newton and Jacobian-reuse rules are those of scipy's ``Radau``
(Hairer & Wanner's RADAU5: the step is kept when the proposed change is below 1.2 so the LU
factors are reused, the Jacobian is refreshed only when Newton converges slowly), transcribed
to numba so that a whole segment between two switches runs without entering Python
(``radau.integrate_segment``). Changes of implementation, not of method:

- the linear systems are solved by blocks of the state layout (``radau_blocks``);
- the error and Newton norms are the larger of the RMS over the driveline and energy
  states and the RMS over the thermal block, so
  each block meets the tolerance on its own and the driveline's step control is the one it
  had without the thermal states (it moves only where the thermal error would be larger);
  the first step size is chosen from the driveline states alone (the nodes start at rest);
- the Jacobian is a forward difference in compiled code, one group of columns at a time.

Times in s, states in the model's SI units.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import njit

from clutch_judder.solve import compiled_model as cm
from clutch_judder.solve.compile_cache import drop_stale_cache
from clutch_judder.solve.radau_blocks import (FACTOR_INDEX, FACTOR_WIDTH, N, N_CORE,
                                              block_solve, factorise, record_couplings)
from clutch_judder.solve.reference import STATE_SCALE, column_groups

S6 = 6.0 ** 0.5
C = np.array([(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0])
E = np.array([-13.0 - 7.0 * S6, -13.0 + 7.0 * S6, -1.0]) / 3.0
MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)
MU_COMPLEX = (3.0 + 0.5 * (3.0 ** (1.0 / 3.0) - 3.0 ** (2.0 / 3.0))
              - 0.5j * (3.0 ** (5.0 / 6.0) + 3.0 ** (7.0 / 6.0)))
T = np.array([[0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
              [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
              [1.0, 1.0, 0.0]])
TI = np.array([[4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
               [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
               [0.50287263494578682, -2.57192694985560522, 0.59603920482822492]])
P_DENSE = np.array([[13.0 / 3.0 + 7.0 * S6 / 3.0, -23.0 / 3.0 - 22.0 * S6 / 3.0, 10.0 / 3.0 + 5.0 * S6],
                    [13.0 / 3.0 - 7.0 * S6 / 3.0, -23.0 / 3.0 + 22.0 * S6 / 3.0, 10.0 / 3.0 - 5.0 * S6],
                    [1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0]])
NEWTON_MAXITER = 6
MIN_FACTOR, MAX_FACTOR = 0.2, 10.0
JAC_REL_STEP = float(np.sqrt(np.finfo(float).eps))
EPS = float(np.finfo(float).eps)
# slots of the counts array
N_STEPS, N_RHS, N_JAC, N_LU, N_RHS_JAC = 0, 1, 2, 3, 4
# slots of the scratch tuple (``new_scratch``): Newton's transformed increments, stage
# derivatives and increment change (3, N), the predicted stages (3, N), rows (N_ROWS, N),
# the complex right-hand side, signals; and the rows' slots
W3, F3, DW3, Z03, R, FC, SIG = range(7)
YI, FR, ZE, ERR, SCALE_NEWTON, SCALE_ERROR, YBUF, DYDT, YP, F1, STEPS = range(11)
N_ROWS = 11


@njit(cache=True)
def _scaled_rms_of(x, scale, lo, hi):
    """RMS of x / scale over the states lo..hi-1; x is (N,) or (3, N), scale (N,)."""
    s = 0.0
    if x.ndim == 1:
        for j in range(lo, hi):
            v = x.flat[j] / scale[j]
            s += v * v
        return math.sqrt(s / (hi - lo))
    for i in range(x.shape[0]):
        for j in range(lo, hi):
            v = x[i, j] / scale[j]
            s += v * v
    return math.sqrt(s / (x.shape[0] * (hi - lo)))


@njit(cache=True)
def _scaled_rms(x, scale):
    """The error norm: the larger of the driveline's and the thermal block's scaled RMS."""
    return max(_scaled_rms_of(x, scale, 0, N_CORE), _scaled_rms_of(x, scale, N_CORE, N))


@njit(cache=True)
def _mix(a, b, out):
    """out = a @ b for a (3, 3) and b (3, N), without a BLAS call (too small to pay)."""
    for j in range(b.shape[1]):
        b0, b1, b2 = b[0, j], b[1, j], b[2, j]
        for i in range(3):
            out[i, j] = a[i, 0] * b0 + a[i, 1] * b1 + a[i, 2] * b2


@njit(cache=True)
def all_finite(x):
    """Whether every entry of x (any shape) is finite (``np.all(np.isfinite(x))``)."""
    for v in x.flat:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _rms(x):
    s = 0.0
    for v in x.flat:
        s += v * v
    return math.sqrt(s / x.size)


def jacobian_plan(pattern: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The grouped differencing of ``jacobian`` for a sparsity pattern (N, N) bool.

    Returns (groups, rows), int arrays: ``groups[g]`` = [count, columns...] of group g (the
    greedy colouring ``reference.column_groups``: no two columns of a group share a row of
    the pattern), ``rows[j]`` = [count, rows...] of column j's pattern entries.
    """
    colour = column_groups(pattern)
    groups = np.zeros((int(colour.max()) + 1, N + 1), dtype=FACTOR_INDEX)
    rows = np.zeros((N, N + 1), dtype=FACTOR_INDEX)
    for j in np.flatnonzero(colour >= 0):
        g = colour[j]
        groups[g, 0] += 1
        groups[g, groups[g, 0]] = j
        entries = np.flatnonzero(pattern[:, j])
        rows[j, 0], rows[j, 1:1 + entries.size] = entries.size, entries
    return groups, rows


@njit(cache=True)
def jacobian(t, y, f0, m, disc, scale, jac, counts, scratch, coupling, plan):
    """Forward-difference Jacobian of the implicit states' columns (energy columns zero),
    and its ``coupling`` array.

    ``plan`` = (groups, rows) of ``jacobian_plan``: the columns of a group are perturbed
    together (their pattern rows are disjoint and hold everything they can change), so one
    evaluation differences the whole group; column j is read on its pattern rows, the rest
    of it is zero. Column j's step is ``JAC_REL_STEP * max(|y_j|, scale_j)``, representable.
    """
    mode, offset, direction = disc
    rows, sig = scratch[R], scratch[SIG]
    yp, f1, steps = rows[YP], rows[F1], rows[STEPS]
    groups, col_rows = plan
    yp[:] = y
    jac[:, :] = 0.0
    for g in range(groups.shape[0]):
        for q in range(1, 1 + groups[g, 0]):
            j = groups[g, q]
            step = JAC_REL_STEP * max(abs(y[j]), scale[j])
            steps[j] = (y[j] + step) - y[j]
            yp[j] = y[j] + steps[j]
        cm.evaluate(t, yp, m, mode, offset, direction, f1, sig)
        for q in range(1, 1 + groups[g, 0]):
            j = groups[g, q]
            yp[j] = y[j]
            for r in range(1, 1 + col_rows[j, 0]):
                i = col_rows[j, r]        # an unchanged row gives +0.0, as the difference
                jac[i, j] = (f1[i] - f0[i]) / steps[j] if f1[i] != f0[i] else 0.0
    record_couplings(jac, coupling)
    counts[N_JAC] += 1
    counts[N_RHS_JAC] += groups.shape[0]


@njit(cache=True)
def _newton_rhs(f, w, mr, mc, fr, fc):
    """Newton's right-hand sides in the transformed variables: fr = (TI f)_0 - mr w_0 and
    fc = (TI f)_1 + i (TI f)_2 - mc (w_1 + i w_2), with the complex products written out
    (a real times a complex number is two real products; the complex arithmetic's extra
    terms are products with an exact zero, which leave the values alone)."""
    for j in range(N):
        f0, f1, f2, w1, w2 = f[0, j], f[1, j], f[2, j], w[1, j], w[2, j]
        fr[j] = f0 * TI[0, 0] + f1 * TI[0, 1] + f2 * TI[0, 2] - mr * w[0, j]
        re = f0 * TI[1, 0] + f1 * TI[1, 1] + f2 * TI[1, 2]
        im = f0 * TI[2, 0] + f1 * TI[2, 1] + f2 * TI[2, 2]
        fc[j] = complex(re - (mc.real * w1 - mc.imag * w2), im - (mc.real * w2 + mc.imag * w1))


@njit(cache=True)
def _newton(t, y, h, z0, scale, tol, m, disc, fac, z, scratch):
    """Simplified Newton on the collocation system (scipy's ``solve_collocation_system``).

    ``fac`` = (jac, coupling, lu_r, piv_r, lu_c, piv_c). Writes the stage increments into ``z``
    (3, N); returns (converged, iterations, last contraction rate or NaN, RHS calls).
    """
    jac, coupling, lu_r, piv_r, lu_c, piv_c = fac
    mode, offset, direction = disc
    mr, mc = MU_REAL / h, MU_COMPLEX / h
    w, f, dw, rows, fc, sig = (scratch[W3], scratch[F3], scratch[DW3], scratch[R],
                               scratch[FC], scratch[SIG])
    yi, fr = rows[YI], rows[FR]
    _mix(TI, z0, w)
    z[:, :] = z0
    dw_norm_old, rate, n_rhs = -1.0, math.nan, 0
    for k in range(NEWTON_MAXITER):
        for i in range(3):
            for j in range(N):
                yi[j] = y[j] + z[i, j]
            cm.evaluate(t + h * C[i], yi, m, mode, offset, direction, f[i], sig)
        n_rhs += 3
        if not all_finite(f):
            return False, k + 1, rate, n_rhs
        _newton_rhs(f, w, mr, mc, fr, fc)
        block_solve(lu_r, piv_r, jac, coupling, mr, fr)
        block_solve(lu_c, piv_c, jac, coupling, mc, fc)
        for j in range(N):
            dw[0, j], dw[1, j], dw[2, j] = fr[j], fc[j].real, fc[j].imag
        dw_norm = _scaled_rms(dw, scale)
        if dw_norm_old >= 0.0:
            rate = dw_norm / dw_norm_old
            if rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * dw_norm > tol:
                return False, k + 1, rate, n_rhs
        w += dw
        _mix(T, w, z)
        if dw_norm == 0.0 or (dw_norm_old >= 0.0 and rate / (1.0 - rate) * dw_norm < tol):
            return True, k + 1, rate, n_rhs
        dw_norm_old = dw_norm
    return False, NEWTON_MAXITER, rate, n_rhs


@njit(cache=True)
def _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old):
    """Step-size factor from the error (Gustafsson's predictive control, as scipy)."""
    if math.isnan(error_norm_old) or math.isnan(h_abs_old) or error_norm == 0.0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** 0.25
    if error_norm == 0.0:
        return math.inf
    return min(1.0, multiplier) * error_norm ** -0.25


@njit(cache=True)
def dense_value(dense, tq, out):
    """The collocation polynomial of the last step at time tq into ``out``.

    ``dense`` = (t_old, h, y_old, q) with q = Z^T P (N, 3).
    """
    t_old, h, y_old, q = dense
    x = (tq - t_old) / h
    x2 = x * x
    x3 = x2 * x
    for j in range(N):
        out[j] = y_old[j] + q[j, 0] * x + q[j, 1] * x2 + q[j, 2] * x3


@njit(cache=True)
def initial_step(t0, y0, f0, t_bound, m, disc, rtol, atol, counts):
    """First step size [s] (scipy's ``select_initial_step`` with error order 3)."""
    interval = abs(t_bound - t0)
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _rms((y0 / scale)[:N_CORE]), _rms((f0 / scale)[:N_CORE])
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    f1 = np.empty(N)
    sig = np.empty(cm.N_OUTPUT_SIGNALS)
    cm.evaluate(t0 + h0, y0 + h0 * f0, m, disc[0], disc[1], disc[2], f1, sig)
    counts[N_RHS] += 1
    d2 = _rms(((f1 - f0) / scale)[:N_CORE]) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 4.0)
    return min(100.0 * h0, h1, interval)


# slots of the stepper's scalar state
H_ABS, H_ABS_OLD, ERR_OLD, T_OLD, H_DENSE, HAVE_DENSE, HAVE_LU, CURRENT_JAC = range(8)


@njit(cache=True)
def _trial(t, y, h, m, disc, rtol, atol, newton_tol, work, counts):
    """Newton on one trial step of size h, refreshing Jacobian and LU as RADAU5 does.

    Returns (converged, iterations, rate); the stage increments are in work's z.
    """
    sc, jac, lu_r, piv_r, lu_c, piv_c, q, y_old, f, z, scratch, coupling, plan = work
    z0, rows = scratch[Z03], scratch[R]
    ybuf, scale = rows[YBUF], rows[SCALE_NEWTON]
    if sc[HAVE_DENSE] != 0.0:
        for i in range(3):
            dense_value((sc[T_OLD], sc[H_DENSE], y_old, q), t + h * C[i], ybuf)
            for j in range(N):
                z0[i, j] = ybuf[j] - y[j]
    else:
        z0[:, :] = 0.0
    for j in range(N):
        scale[j] = atol[j] + abs(y[j]) * rtol
    while True:
        if sc[HAVE_LU] == 0.0:
            factorise(jac, coupling, MU_REAL / h, MU_COMPLEX / h, lu_r, piv_r, lu_c, piv_c)
            counts[N_LU] += 2
            sc[HAVE_LU] = 1.0
        ok, n_iter, rate, n_rhs = _newton(t, y, h, z0, scale, newton_tol, m, disc,
                                          (jac, coupling, lu_r, piv_r, lu_c, piv_c), z,
                                          scratch)
        counts[N_RHS] += n_rhs
        if ok or sc[CURRENT_JAC] != 0.0:
            return ok, n_iter, rate
        jacobian(t, y, f, m, disc, STATE_SCALE, jac, counts, scratch, coupling, plan)
        sc[CURRENT_JAC], sc[HAVE_LU] = 1.0, 0.0


@njit(cache=True)
def take_step(t, y, t_bound, m, disc, rtol, atol, newton_tol, work, counts, y_new):
    """One accepted Radau step from (t, y) (scipy's ``Radau._step_impl``); returns t_new.

    Returns NaN if the step size fell below the resolution of t.
    """
    sc, jac, lu_r, piv_r, lu_c, piv_c, q, y_old, f, z, scratch, coupling, plan = work
    rows = scratch[R]
    ze, error, scale = rows[ZE], rows[ERR], rows[SCALE_ERROR]
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    h_abs, h_abs_old, err_old = sc[H_ABS], sc[H_ABS_OLD], sc[ERR_OLD]
    if h_abs < min_step:
        h_abs, h_abs_old, err_old = min_step, math.nan, math.nan
    rejected = False
    while True:
        if h_abs < min_step:
            return math.nan
        t_new = min(t + h_abs, t_bound)
        h = t_new - t
        h_abs = abs(h)
        ok, n_iter, rate = _trial(t, y, h, m, disc, rtol, atol, newton_tol, work, counts)
        if not ok:
            h_abs *= 0.5
            sc[HAVE_LU] = 0.0
            continue
        for j in range(N):
            y_new[j] = y[j] + z[2, j]
            ze[j] = (z[0, j] * E[0] + z[1, j] * E[1] + z[2, j] * E[2]) / h
            error[j] = f[j] + ze[j]
            scale[j] = atol[j] + np.maximum(abs(y[j]), abs(y_new[j])) * rtol
        block_solve(lu_r, piv_r, jac, coupling, MU_REAL / h, error)
        error_norm = _scaled_rms(error, scale)
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        if rejected and error_norm > 1.0:
            y_err, f_err = rows[YBUF], rows[DYDT]
            for j in range(N):
                y_err[j] = y[j] + error[j]
            cm.evaluate(t, y_err, m, disc[0], disc[1], disc[2], f_err, scratch[SIG])
            counts[N_RHS] += 1
            for j in range(N):
                error[j] = f_err[j] + ze[j]
            block_solve(lu_r, piv_r, jac, coupling, MU_REAL / h, error)
            error_norm = _scaled_rms(error, scale)
        if error_norm <= 1.0:
            break
        factor = _predict_factor(h_abs, h_abs_old, error_norm, err_old)
        h_abs *= max(MIN_FACTOR, safety * factor)
        sc[HAVE_LU] = 0.0
        rejected = True
    _accept(t, y, t_new, (h_abs, h_abs_old, err_old, h, n_iter, rate, error_norm, safety),
            m, disc, work, counts, y_new)
    return t_new


@njit(cache=True)
def _accept(t, y, t_new, ctl, m, disc, work, counts, y_new):
    """Bookkeeping after an accepted step: next step size, Jacobian reuse, dense output.

    ``ctl`` = (h_abs, h_abs_old, err_old, h, n_iter, rate, error_norm, safety) of the step.
    """
    sc, jac, lu_r, piv_r, lu_c, piv_c, q, y_old, f, z, scratch, coupling, plan = work
    h_abs, h_abs_old, err_old, h, n_iter, rate, error_norm, safety = ctl
    recompute_jac = n_iter > 2 and rate > 1e-3
    factor = _predict_factor(h_abs, h_abs_old, error_norm, err_old)
    factor = min(MAX_FACTOR, safety * factor)
    if not recompute_jac and factor < 1.2:
        factor = 1.0
    else:
        sc[HAVE_LU] = 0.0
    y_old[:] = y
    cm.evaluate(t_new, y_new, m, disc[0], disc[1], disc[2], f, scratch[SIG])
    counts[N_RHS] += 1
    if recompute_jac:
        jacobian(t_new, y_new, f, m, disc, STATE_SCALE, jac, counts, scratch, coupling,
                  plan)
        sc[CURRENT_JAC] = 1.0
    else:
        sc[CURRENT_JAC] = 0.0
    sc[H_ABS_OLD], sc[ERR_OLD], sc[H_ABS] = sc[H_ABS], error_norm, h_abs * factor
    sc[T_OLD], sc[H_DENSE], sc[HAVE_DENSE] = t, h, 1.0
    for j in range(N):
        for c in range(3):
            q[j, c] = z[0, j] * P_DENSE[0, c] + z[1, j] * P_DENSE[1, c] + z[2, j] * P_DENSE[2, c]




@njit(cache=True)
def new_work(plan):
    """The stepper's arrays: scalars, Jacobian, LU factors, dense output, last f, stages,
    the scratch arrays its steps reuse (``new_scratch``), the Jacobian's coupling array;
    and the Jacobian's ``plan`` (``jacobian_plan``)."""
    return (np.zeros(8), np.zeros((N, N)), np.zeros((N, N)),
            np.zeros((N, FACTOR_WIDTH), dtype=FACTOR_INDEX),
            np.zeros((N, N), dtype=np.complex128), np.zeros((N, FACTOR_WIDTH), dtype=FACTOR_INDEX),
            np.zeros((N, 3)), np.zeros(N), np.zeros(N), np.zeros((3, N)), new_scratch(),
            np.zeros((N + 1, N + 1), dtype=FACTOR_INDEX), plan)


@njit(cache=True)
def new_scratch():
    """Work arrays written and read within one call (slots W3 ... SIG): allocated once per
    segment instead of in every Newton iteration, step and output sample."""
    return (np.zeros((3, N)), np.zeros((3, N)), np.zeros((3, N)), np.zeros((3, N)),
            np.zeros((N_ROWS, N)), np.zeros(N, dtype=np.complex128),
            np.zeros(cm.N_OUTPUT_SIGNALS))


drop_stale_cache(sys.modules[__name__], take_step)   # the files of BAKED_MODULES
