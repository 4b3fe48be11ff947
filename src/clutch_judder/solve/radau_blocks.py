"""The linear algebra of the compiled Radau IIA: LU factors of (mu I - J) on the blocks of the
driveline's state layout, and their solves (``radau_step`` steps with them).

The energy integrals (seven, and the heat lost to ambient) feed nothing, so the Jacobian's
columns for them are zero and ``(mu/h) I - J`` is block lower triangular: only its leading
23 x 23 block (the driveline and the road block) and the 5 x 5 block of the thermal nodes are
factorised, the thermal rows are solved after the driveline's, the energy rows by
substitution: exact while no driveline row depends on a node (every mu(v) material). When one
does (a mu(v, T, p) law: the Jacobian's driveline rows have non-zero thermal columns), the
joint 28 x 28 block of both is factorised instead (``coupled``), exact again. The
factorisation and the substitutions skip exact zeros only, so the values are the dense
algorithm's (tests/unit/test_radau_blocks.py). Dimensionless: the shifts ``mu`` [1/s] and J
[1/s] come from the caller.
"""

from __future__ import annotations

import sys

import numpy as np
from numba import njit

from clutch_judder.model import driveline as dv
from clutch_judder.solve.compile_cache import drop_stale_cache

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
def coupled(jac):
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
def record_couplings(jac, coupling):
    """The Jacobian's coupling array (``JOINT_FLAG``'s comment) for ``jac``."""
    joint = coupled(jac)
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
def block_solve(lu, piv, jac, coupling, mu_h, b):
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
def factorise(jac, coupling, mr, mc, lu_r, piv_r, lu_c, piv_c):
    """LU factors of mr I - J and mc I - J (the real and the complex shift, ``MU_REAL / h``
    and ``MU_COMPLEX / h`` for a step h): the driveline and thermal blocks apart, or (a
    driveline row depends on a node: ``coupling``) the joint block."""
    if coupling[JOINT_FLAG] == 1:
        _factor_block(jac, mr, mc, JOINT, lu_r, piv_r, lu_c, piv_c)
    else:
        _factor_block(jac, mr, mc, DRIVELINE, lu_r, piv_r, lu_c, piv_c)
        _factor_block(jac, mr, mc, NODES, lu_r, piv_r, lu_c, piv_c)


drop_stale_cache(sys.modules[__name__], factorise)   # the files of BAKED_MODULES
