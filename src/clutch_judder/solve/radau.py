"""A compiled Radau IIA (order 5) stepper with event location, for one engagement segment.

The method and its step-size, Newton and Jacobian-reuse rules are those of scipy's ``Radau``
(Hairer & Wanner's RADAU5: the step is kept when the proposed change is below 1.2 so the LU
factors are reused, the Jacobian is refreshed only when Newton converges slowly), transcribed
to numba so that a whole segment between two switches runs without entering Python. Two
changes of implementation, not of method:

- the energy integrals (seven, and the heat lost to ambient) feed nothing, so the Jacobian's
  columns for them are zero and ``(mu/h) I - J`` is block lower triangular: only its leading
  23 x 23 block (the driveline and the road block) and the 5 x 5 block of the thermal nodes are factorised, the
  thermal rows are solved after the driveline's, the energy rows by substitution: exact
  while no driveline row depends on a node (every mu(v) material). When one does (a
  mu(v, T, p) law: the Jacobian's driveline rows have non-zero thermal columns), the joint
  28 x 28 block of both is factorised instead (``_coupled``), exact again;
- the error and Newton norms are the larger of the RMS over the driveline and energy
  states and the RMS over the thermal block, so
  each block meets the tolerance on its own and the driveline's step control is the one it
  had without the thermal states (it moves only where the thermal error would be larger);
  the first step size is chosen from the driveline states alone (the nodes start at rest);
- the Jacobian is a forward difference in compiled code, one column at a time.

After each accepted step the mode's switching function (``compiled_model.switching_value``)
is checked; a sign change from positive to non-positive is located on the step's collocation
polynomial by the Illinois method to ``EVENT_XTOL_S`` and the segment ends there. Output
samples inside the step are taken from the same polynomial, with their signals.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
from numba import njit

from clutch_judder.model import driveline as dv
from clutch_judder.solve import compiled_model as cm
from clutch_judder.solve.hybrid import EVENT_XTOL_S
from clutch_judder.solve.reference import STATE_SCALE, column_groups

N = dv.N_STATES
N_IMPLICIT = dv.E_ENG                 # the states before the energy integrals
N_CORE = dv.N_CORE                    # the driveline and energy states (the first norm)
TEMP, N_NODES = dv.TEMP, dv.N_NODES   # the thermal nodes: their own block
INTEGRALS = np.array(list(range(N_IMPLICIT, N_CORE)) + [dv.E_AMB])
DRIVELINE = np.arange(N_IMPLICIT)                          # the blocks factorised
NODES = np.arange(TEMP, TEMP + N_NODES)
JOINT = np.concatenate((DRIVELINE, NODES))
# A factorisation's index array (N, FACTOR_WIDTH), one row per state: the row it was swapped
# with (PIVOT), then the non-zero entries its substitutions use, as column lists: N_L of L
# from slot L_AT, N_U of U from U_AT.
PIVOT, N_L, N_U = range(3)
L_AT, U_AT = 3, 3 + N
FACTOR_WIDTH = 3 + 2 * N
FACTOR_INDEX = np.int16    # small: the index arrays stay in the L1 cache with the factors
# The Jacobian's coupling array (N + 1, N + 1), set with each Jacobian: row i holds the count
# and the list of the columns j with J[i, j] != 0 that the substitutions of the thermal rows
# (their driveline columns, blocks apart) and the energy rows (driveline and thermal
# columns) use; entry [JOINT_FLAG] is 1 when the joint block is factorised, 0 otherwise.
JOINT_FLAG = (N, 0)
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
MAX_EVENT_ITERATIONS = 200
# statuses returned by integrate_segment
DONE, EVENT, STEP_TOO_SMALL, DIVERGED, BAD_SWITCH, TOO_MANY_STEPS = 0, 1, -1, -2, -3, -4
# slots of the counts array
N_STEPS, N_RHS, N_JAC, N_LU, N_RHS_JAC = 0, 1, 2, 3, 4
# slots of the scratch tuple (``new_scratch``): Newton's transformed increments, stage
# derivatives and increment change (3, N), the predicted stages (3, N), rows (N_ROWS, N),
# the complex right-hand side, signals; and the rows' slots
W3, F3, DW3, Z03, R, FC, SIG = range(7)
YI, FR, ZE, ERR, SCALE_NEWTON, SCALE_ERROR, YBUF, DYDT, YP, F1, STEPS = range(11)
N_ROWS = 11


@njit(cache=True, inline="always")
def _magnitude(v):
    """|Re v| + |Im v|: a pivot size as good as |v| and cheaper for complex v."""
    return abs(v.real) + abs(v.imag)


@njit(cache=True)
def _lu_factor(a, piv, idx):
    """In-place LU with partial pivoting of the block of ``a`` on rows and columns ``idx``
    (increasing state indices); ``piv[k, PIVOT]`` is the state index row k was swapped with,
    and the non-zero entries of each factor row are recorded in ``piv`` for the solves.

    Each elimination subtracts the pivot row's non-zero entries only: a zero entry would
    subtract an exact zero, so the factors are those of the dense elimination, value for
    value (``tests/unit/test_radau_blocks.py`` checks the solves exactly).
    """
    n = idx.size
    for kk in range(n):
        k = idx[kk]
        p, big = kk, _magnitude(a[k, k])
        for ii in range(kk + 1, n):
            if _magnitude(a[idx[ii], k]) > big:
                p, big = ii, _magnitude(a[idx[ii], k])
        piv[k, PIVOT] = idx[p]
        if p != kk:
            for jj in range(n):
                j = idx[jj]
                a[k, j], a[idx[p], j] = a[idx[p], j], a[k, j]
        n_u = 0
        for jj in range(kk + 1, n):
            if a[k, idx[jj]] != 0.0:
                piv[k, U_AT + n_u] = idx[jj]
                n_u += 1
        piv[k, N_U] = n_u
        if a[k, k] == 0.0:
            continue
        inv = 1.0 / a[k, k]
        for ii in range(kk + 1, n):
            i = idx[ii]
            if a[i, k] != 0.0:
                a[i, k] *= inv
                f = a[i, k]
                for q in range(U_AT, U_AT + n_u):
                    a[i, piv[k, q]] -= f * a[k, piv[k, q]]
    for ii in range(n):
        i = idx[ii]
        n_l = 0
        for jj in range(ii):
            if a[i, idx[jj]] != 0.0:
                piv[i, L_AT + n_l] = idx[jj]
                n_l += 1
        piv[i, N_L] = n_l


@njit(cache=True)
def _lu_factor_range(a, piv, lo, n):
    """``_lu_factor`` on the contiguous block lo..n-1 (direct indexing: the hot path)."""
    for k in range(lo, n):
        p, big = k, _magnitude(a[k, k])
        for i in range(k + 1, n):
            if _magnitude(a[i, k]) > big:
                p, big = i, _magnitude(a[i, k])
        piv[k, PIVOT] = p
        if p != k:
            for j in range(lo, n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        n_u = 0
        for j in range(k + 1, n):      # branch-free: the pattern is unpredictable
            piv[k, U_AT + n_u] = j
            n_u += a[k, j] != 0.0
        piv[k, N_U] = n_u
        if a[k, k] == 0.0:
            continue
        n_rows = 0                     # the rows below with a non-zero in column k, kept in
        for i in range(k + 1, n):      # row k's L slots (its L columns are recorded last)
            piv[k, L_AT + n_rows] = i
            n_rows += a[i, k] != 0.0
        inv = 1.0 / a[k, k]
        for r in range(L_AT, L_AT + n_rows):
            i = piv[k, r]
            a[i, k] *= inv
            f = a[i, k]
            for q in range(U_AT, U_AT + n_u):
                a[i, piv[k, q]] -= f * a[k, piv[k, q]]
    for i in range(lo, n):
        n_l = 0
        for j in range(lo, i):
            piv[i, L_AT + n_l] = j
            n_l += a[i, j] != 0.0
        piv[i, N_L] = n_l


@njit(cache=True)
def _lu_solve(lu, piv, idx, b):
    """Solve with the factors of ``_lu_factor(lu, piv, idx)``, the entries ``b[idx]`` in place.

    The substitutions run over each row's recorded non-zero entries, in the dense order: a
    zero entry's term is an exact zero, so the result is the dense substitution's.
    """
    n = idx.size
    for kk in range(n):
        k = idx[kk]
        p = piv[k, PIVOT]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for ii in range(n):
        i = idx[ii]
        s = b[i]
        for q in range(L_AT, L_AT + piv[i, N_L]):
            s -= lu[i, piv[i, q]] * b[piv[i, q]]
        b[i] = s
    for ii in range(n - 1, -1, -1):
        i = idx[ii]
        s = b[i]
        for q in range(U_AT, U_AT + piv[i, N_U]):
            s -= lu[i, piv[i, q]] * b[piv[i, q]]
        b[i] = s / lu[i, i]


@njit(cache=True)
def _lu_solve_range(lu, piv, lo, n, b):
    """``_lu_solve`` on the contiguous block lo..n-1."""
    for k in range(lo, n):
        p = piv[k, PIVOT]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(lo, n):
        s = b[i]
        for q in range(L_AT, L_AT + piv[i, N_L]):
            s -= lu[i, piv[i, q]] * b[piv[i, q]]
        b[i] = s
    for i in range(n - 1, lo - 1, -1):
        s = b[i]
        for q in range(U_AT, U_AT + piv[i, N_U]):
            s -= lu[i, piv[i, q]] * b[piv[i, q]]
        b[i] = s / lu[i, i]


@njit(cache=True)
def _coupled(jac):
    """Whether a driveline row depends on a thermal node (a friction law with mu(T))."""
    for i in range(N_IMPLICIT):
        for j in range(TEMP, TEMP + N_NODES):
            if jac[i, j] != 0.0:
                return True
    return False


@njit(cache=True)
def _record_coupling(jac, coupling, row, lo, hi):
    """Append the non-zero entries jac[row, lo:hi] to the row's coupling columns."""
    q = 1 + coupling[row, 0]
    for j in range(lo, hi):
        coupling[row, q] = j
        q += jac[row, j] != 0.0
    coupling[row, 0] = q - 1


@njit(cache=True)
def _record_couplings(jac, coupling):
    """The Jacobian's coupling array (``JOINT_FLAG``'s comment) for ``jac``."""
    joint = _coupled(jac)
    coupling[JOINT_FLAG] = 1 if joint else 0
    for i in NODES:
        coupling[i, 0] = 0
        if not joint:
            _record_coupling(jac, coupling, i, 0, N_IMPLICIT)
    for e in INTEGRALS:
        coupling[e, 0] = 0
        _record_coupling(jac, coupling, e, 0, N_IMPLICIT)
        _record_coupling(jac, coupling, e, TEMP, TEMP + N_NODES)


@njit(cache=True)
def _add_coupling(jac, coupling, i, b):
    """b[i] + the sum of jac[i, j] b[j] over the row's coupling columns, in order: the
    dense sum's value (a zero entry adds an exact zero)."""
    s = b[i]
    for q in range(1, 1 + coupling[i, 0]):
        s += jac[i, coupling[i, q]] * b[coupling[i, q]]
    return s


@njit(cache=True)
def _block_solve(lu, piv, jac, coupling, mu_h, b):
    """Solve ((mu/h) I - J) x = b in place: the driveline block, then the thermal block
    (or both at once when coupled), then the energies by substitution (module doc)."""
    if coupling[JOINT_FLAG] == 1:
        _lu_solve(lu, piv, JOINT, b)
    else:
        _lu_solve_range(lu, piv, 0, N_IMPLICIT, b)
        for i in range(TEMP, TEMP + N_NODES):
            b[i] = _add_coupling(jac, coupling, i, b)
        _lu_solve_range(lu, piv, TEMP, TEMP + N_NODES, b)
    for e in INTEGRALS:
        b[e] = _add_coupling(jac, coupling, e, b) / mu_h


@njit(cache=True)
def _factor_block(jac, mr, mc, idx, lu_r, piv_r, lu_c, piv_c):
    """Factors of (mr I - J) and (mc I - J) on the block ``idx`` (contiguous: direct)."""
    lo, hi = idx[0], idx[-1] + 1
    if hi - lo != idx.size:
        for i in idx:
            for j in idx:
                lu_r[i, j] = -jac[i, j]
                lu_c[i, j] = -jac[i, j]
            lu_r[i, i] += mr
            lu_c[i, i] += mc
        _lu_factor(lu_r, piv_r, idx)
        _lu_factor(lu_c, piv_c, idx)
        return
    for i in range(lo, hi):
        for j in range(lo, hi):
            lu_r[i, j] = -jac[i, j]
            lu_c[i, j] = -jac[i, j]
        lu_r[i, i] += mr
        lu_c[i, i] += mc
    _lu_factor_range(lu_r, piv_r, lo, hi)
    _lu_factor_range(lu_c, piv_c, lo, hi)


@njit(cache=True)
def _factorise(jac, coupling, h, lu_r, piv_r, lu_c, piv_c):
    """LU factors of (MU_REAL/h) I - J and (MU_COMPLEX/h) I - J: the driveline and thermal
    blocks apart, or (a driveline row depends on a node: ``coupling``) the joint block."""
    mr, mc = MU_REAL / h, MU_COMPLEX / h
    if coupling[JOINT_FLAG] == 1:
        _factor_block(jac, mr, mc, JOINT, lu_r, piv_r, lu_c, piv_c)
    else:
        _factor_block(jac, mr, mc, DRIVELINE, lu_r, piv_r, lu_c, piv_c)
        _factor_block(jac, mr, mc, NODES, lu_r, piv_r, lu_c, piv_c)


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
def _all_finite(x):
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
    """The grouped differencing of ``_jacobian`` for a sparsity pattern (N, N) bool.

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
def _jacobian(t, y, f0, m, disc, scale, jac, counts, scratch, coupling, plan):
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
    _record_couplings(jac, coupling)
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
        if not _all_finite(f):
            return False, k + 1, rate, n_rhs
        _newton_rhs(f, w, mr, mc, fr, fc)
        _block_solve(lu_r, piv_r, jac, coupling, mr, fr)
        _block_solve(lu_c, piv_c, jac, coupling, mc, fc)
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
def _initial_step(t0, y0, f0, t_bound, m, disc, rtol, atol, counts):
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
            _factorise(jac, coupling, h, lu_r, piv_r, lu_c, piv_c)
            counts[N_LU] += 2
            sc[HAVE_LU] = 1.0
        ok, n_iter, rate, n_rhs = _newton(t, y, h, z0, scale, newton_tol, m, disc,
                                          (jac, coupling, lu_r, piv_r, lu_c, piv_c), z,
                                          scratch)
        counts[N_RHS] += n_rhs
        if ok or sc[CURRENT_JAC] != 0.0:
            return ok, n_iter, rate
        _jacobian(t, y, f, m, disc, STATE_SCALE, jac, counts, scratch, coupling, plan)
        sc[CURRENT_JAC], sc[HAVE_LU] = 1.0, 0.0


@njit(cache=True)
def _step(t, y, t_bound, m, disc, rtol, atol, newton_tol, work, counts, y_new):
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
        _block_solve(lu_r, piv_r, jac, coupling, MU_REAL / h, error)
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
            _block_solve(lu_r, piv_r, jac, coupling, MU_REAL / h, error)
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
        _jacobian(t_new, y_new, f, m, disc, STATE_SCALE, jac, counts, scratch, coupling,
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
def sample(tq, y, m, disc, out_y, out_sig):
    """One output sample: the state (disc slots written while stuck), signals and inputs."""
    out_y[:] = y
    _complete_sample(tq, m, disc, out_y, out_sig)


@njit(cache=True)
def _complete_sample(tq, m, disc, out_y, out_sig):
    """``sample`` on a state already in ``out_y``."""
    mode, offset, direction = disc
    if mode == cm.STUCK:
        out_y[dv.TH + 1] = out_y[dv.TH] + offset
        out_y[dv.W + 1] = out_y[dv.W]
    cm.signals(tq, out_y, m, mode, offset, direction, out_sig)
    out_sig[cm.PEDAL] = cm.pedal_travel(m, tq)
    out_sig[cm.THROTTLE] = cm.throttle_at(m, tq)


@njit(cache=True)
def _emit(dense, upto, inclusive, m, disc, out, k):
    """Fill the output samples before ``upto`` (and at it if ``inclusive``); return next k."""
    t_out, out_y, out_sig = out
    while k < t_out.size and (t_out[k] < upto or (inclusive and t_out[k] == upto)):
        dense_value(dense, t_out[k], out_y[k])
        _complete_sample(t_out[k], m, disc, out_y[k], out_sig[k])
        k += 1
    return k


@njit(cache=True)
def _locate(lo, g_lo, hi, g_hi, dense, m, disc):
    """Root of g on the step's polynomial in [lo, hi], g(lo) > 0 >= g(hi) (Illinois).

    Returns the bracket's non-positive end once the bracket is below ``EVENT_XTOL_S``.
    """
    ybuf = np.empty(N)
    sig = np.empty(cm.N_OUTPUT_SIGNALS)
    side = 0
    for _ in range(MAX_EVENT_ITERATIONS):
        if hi - lo <= EVENT_XTOL_S or g_hi == 0.0:
            break
        c = hi - g_hi * (hi - lo) / (g_hi - g_lo)
        if not lo < c < hi:
            c = 0.5 * (lo + hi)
        dense_value(dense, c, ybuf)
        g_c = cm.switching_value(c, ybuf, m, disc[0], disc[1], disc[2], sig)
        if g_c > 0.0:
            lo, g_lo = c, g_c
            if side == 1:
                g_hi *= 0.5
            side = 1
        else:
            hi, g_hi = c, g_c
            if side == -1:
                g_lo *= 0.5
            side = -1
    return hi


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


@njit(cache=True)
def _start(t0, y0, t_end, m, disc, rtol, atol, counts, plan):
    """A fresh stepper at (t0, y0): f, Jacobian, first step size (scipy's ``Radau.__init__``)."""
    work = new_work(plan)
    sc, jac, f, scratch, coupling = work[0], work[1], work[8], work[10], work[11]
    cm.evaluate(t0, y0, m, disc[0], disc[1], disc[2], f, scratch[SIG])
    counts[N_RHS] += 1
    _jacobian(t0, y0, f, m, disc, STATE_SCALE, jac, counts, scratch, coupling, plan)
    sc[H_ABS] = _initial_step(t0, y0, f, t_end, m, disc, rtol, atol, counts)
    sc[H_ABS_OLD], sc[ERR_OLD], sc[CURRENT_JAC] = math.nan, math.nan, 1.0
    return work


@njit(cache=True)
def integrate_segment(m, disc, t0, y0, t_end, tol, out, k, counts, max_steps, y_end, plan):
    """Integrate from (t0, y0) to t_end or the first switch, filling output samples.

    Args: m: a ``PackedModel``; disc: (mode, offset, direction); tol: (rtol, atol vector);
    out: (t_out, out_y, out_sig); k: the next output sample; counts: int64 counters
    (N_STEPS...); y_end: receives the final state; plan: the model's ``jacobian_plan``.
    Returns (status, t [s], next k).
    """
    rtol, atol = tol
    newton_tol = max(10.0 * EPS / rtol, min(0.03, rtol ** 0.5))
    work = _start(t0, y0, t_end, m, disc, rtol, atol, counts, plan)
    sig = work[10][SIG]
    t, y, y_new = t0, y0.copy(), np.empty(N)
    g_old = cm.switching_value(t, y, m, disc[0], disc[1], disc[2], sig)
    while t < t_end:
        t_new = _step(t, y, t_end, m, disc, rtol, atol, newton_tol, work, counts, y_new)
        counts[N_STEPS] += 1
        if math.isnan(t_new):
            y_end[:] = y
            return STEP_TOO_SMALL, t, k
        if counts[N_STEPS] > max_steps:
            return TOO_MANY_STEPS, t_new, k
        if not _all_finite(y_new):
            return DIVERGED, t_new, k
        g_new = cm.switching_value(t_new, y_new, m, disc[0], disc[1], disc[2], sig)
        if g_old == 0.0 and g_new < 0.0:
            return BAD_SWITCH, t, k
        dense = (t, t_new - t, work[7], work[6])
        if g_old > 0.0 and g_new <= 0.0:
            t_ev = t_new if g_new == 0.0 else _locate(t, g_old, t_new, g_new, dense, m, disc)
            k = _emit(dense, t_ev, False, m, disc, out, k)
            dense_value(dense, t_ev, y_end)
            return EVENT, t_ev, k
        k = _emit(dense, t_new, True, m, disc, out, k)
        t, g_old = t_new, g_new
        y[:] = y_new
    y_end[:] = y
    return DONE, t, k


# The modules whose source the compiled code depends on (``_drop_stale_cache``).
DIGEST_MODULES = ("clutch_judder.solve.compiled_model", "clutch_judder.solve.packed",
                  "clutch_judder.model.driveline", "clutch_judder.model.thermal",
                  "clutch_judder.model.tyre", "clutch_judder.model.driver",
                  "clutch_judder.solve.reference", "clutch_judder.solve.hybrid")


def _drop_stale_cache() -> None:
    """Forget this module's compiled cache when code or constants it bakes in have changed.

    numba keys a cached function by its own source file only, so machine code cached here
    (which inlines ``compiled_model``) would survive an edit of ``compiled_model.py`` or
    ``packed.py`` and run the old model, and both modules' code bakes in the module-level
    constants it reads from ``model/driveline.py`` (the state layout), ``model/thermal.py``
    (the node layout and links), ``model/tyre.py`` and ``model/driver.py`` (the road
    block's and the pedal's constants), ``solve/reference.py`` (``STATE_SCALE``) and
    ``solve/hybrid.py`` (``EVENT_XTOL_S``). A digest of those files beside the cache
    catches that (``DIGEST_MODULES``, ``compiled_model.drop_stale_cache``); on a mismatch
    every cached function of this module is flushed and recompiled (``compiled_model``
    checks its own cache the same way when it is imported).
    """
    cm.drop_stale_cache(sys.modules[__name__], integrate_segment,
                        tuple(sys.modules[name] for name in DIGEST_MODULES))


_drop_stale_cache()
