"""The compiled Radau's block solve of ((mu/h) I - J) x = b against a dense solve.

The Jacobian of the model has zero columns for the energy integrals, and its driveline rows
have zero thermal columns while mu has no temperature argument: the stepper then factorises
the driveline and the thermal blocks apart. A friction law with mu(T) couples them, and the
joint block is factorised instead. Both must equal numpy's dense solve, for the real and the
complex shift Radau uses.

The factorisation and the substitutions skip the zero entries of a sparse Jacobian (the
model's is ~15 % full); a skipped term is an exact zero, so they must give the values of the
dense algorithm they replace (partial pivoting on |Re| + |Im|, every entry eliminated),
exactly: a Python transcription of that algorithm is the oracle.
"""

from __future__ import annotations

import numpy as np
import pytest

from clutch_judder.model import driveline as dv
from clutch_judder.solve import radau_blocks
from clutch_judder.solve.radau_step import MU_COMPLEX, MU_REAL

H = 1e-3
N = dv.N_STATES


def _jacobian(rng, coupled: bool, density: float = 1.0) -> np.ndarray:
    """A random Jacobian with the model's structure: energy columns zero; thermal columns
    zero in the driveline rows unless ``coupled``; a share ``density`` of the rest kept."""
    jac = rng.normal(size=(N, N)) * 50.0
    jac[rng.uniform(size=(N, N)) > density] = 0.0
    jac[:, list(dv.INTEGRALS)] = 0.0
    if coupled:
        jac[3, dv.TEMP] = 7.0          # at least one driveline row depends on a node
    else:
        jac[:dv.N_CORE, list(dv.THERMAL_NODES)] = 0.0
    return jac


def _factors(jac):
    lu_r, lu_c = np.zeros_like(jac), np.zeros(jac.shape, dtype=np.complex128)
    piv_r, piv_c = (np.zeros((N, radau_blocks.FACTOR_WIDTH), radau_blocks.FACTOR_INDEX)
                    for _ in range(2))
    coupling = np.zeros((N + 1, N + 1), radau_blocks.FACTOR_INDEX)
    radau_blocks.record_couplings(jac, coupling)
    radau_blocks.factorise(jac, coupling, MU_REAL / H, MU_COMPLEX / H, lu_r, piv_r, lu_c, piv_c)
    return (lu_r, piv_r, lu_c, piv_c, coupling)


def _rhs(mu):
    rng = np.random.default_rng(7)
    b = rng.normal(size=N)
    return b + 1j * rng.normal(size=N) if isinstance(mu, complex) else b


def _solve(jac, mu):
    lu_r, piv_r, lu_c, piv_c, coupling = _factors(jac)
    b = _rhs(mu)
    x = b.copy()
    if isinstance(mu, complex):
        radau_blocks.block_solve(lu_c, piv_c, jac, coupling, mu / H, x)
    else:
        radau_blocks.block_solve(lu_r, piv_r, jac, coupling, mu / H, x)
    return b, x


def _dense_lu_solve(a, idx, b):
    """The dense algorithm on Python numbers: LU of a[idx][:, idx] with partial pivoting on
    |Re| + |Im|, then forward and back substitution of b[idx], in place."""
    def size(v):
        return abs(v.real) + abs(v.imag)
    n, piv = len(idx), {}
    for kk in range(n):
        k = idx[kk]
        p = max(range(kk, n), key=lambda ii: (size(a[idx[ii]][k]), -ii))
        piv[k] = idx[p]
        a[k], a[idx[p]] = a[idx[p]], a[k]
        if a[k][k] == 0:
            continue
        inv = 1.0 / a[k][k]
        for i in idx[kk + 1:]:
            a[i][k] *= inv
            if a[i][k] != 0:
                for j in idx[kk + 1:]:
                    a[i][j] -= a[i][k] * a[k][j]
    for k in idx:
        b[k], b[piv[k]] = b[piv[k]], b[k]
    for ii, i in enumerate(idx):
        for j in idx[:ii]:
            b[i] -= a[i][j] * b[j]
    for ii in range(n - 1, -1, -1):
        i = idx[ii]
        for j in idx[ii + 1:]:
            b[i] -= a[i][j] * b[j]
        b[i] /= a[i][i]


def _dense_block_solve(jac, mu, b):
    """The dense block solve (``radau_blocks.block_solve`` before it skipped zeros), on Python
    numbers: driveline block, thermal rows' coupling, thermal block (or the joint block),
    energies by substitution."""
    mu_h = mu / H
    a = [[(mu_h if i == j else 0.0) - jac[i][j] for j in range(N)] for i in range(N)]
    driveline, nodes = list(range(radau_blocks.N_IMPLICIT)), list(dv.THERMAL_NODES)
    x = list(b)
    if radau_blocks.coupled(np.array(jac)):
        _dense_lu_solve(a, driveline + nodes, x)
    else:
        _dense_lu_solve(a, driveline, x)
        for i in nodes:
            for j in driveline:
                x[i] += jac[i][j] * x[j]
        _dense_lu_solve(a, nodes, x)
    for e in dv.INTEGRALS:
        for j in driveline + [j for j in nodes if jac[e][j] != 0.0]:
            x[e] += jac[e][j] * x[j]
        x[e] /= mu_h
    return np.array(x)


@pytest.mark.parametrize("coupled", [False, True], ids=["mu(v)", "mu(v, T)"])
@pytest.mark.parametrize("mu", [MU_REAL, MU_COMPLEX], ids=["real", "complex"])
def test_block_solve_equals_the_dense_solve(coupled, mu):
    jac = _jacobian(np.random.default_rng(3), coupled)
    assert radau_blocks.coupled(jac) == coupled
    b, x = _solve(jac, mu)
    matrix = (mu / H) * np.eye(N) - jac
    np.testing.assert_allclose(x, np.linalg.solve(matrix, b), rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("density", [0.1, 0.3, 1.0])
@pytest.mark.parametrize("coupled", [False, True], ids=["mu(v)", "mu(v, T)"])
@pytest.mark.parametrize("mu", [MU_REAL, MU_COMPLEX], ids=["real", "complex"])
def test_sparse_block_solve_gives_the_dense_algorithms_values(coupled, mu, density):
    for seed in range(5):
        jac = _jacobian(np.random.default_rng(seed), coupled, density)
        b, x = _solve(jac, mu)
        np.testing.assert_array_equal(x, _dense_block_solve(jac.tolist(), mu, b.tolist()))
