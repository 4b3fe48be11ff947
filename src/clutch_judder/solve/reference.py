"""Reference integration of one engagement: stiff implicit steps, exact stick-slip switching.

scipy's ``Radau`` (implicit Runge-Kutta, order 5, L-stable: the axial chain's modes sit at
100-700 Hz while the judder mode is at 7 Hz) is stepped by hand on the Python right-hand side
``driveline.rhs``. After every step the mode's switching function (``solve/hybrid.py``, shared
with the fast solver) is checked; on a sign change the switching instant is found by Brent's
method on the step's dense output (to 1e-12 s), the state there becomes the new initial
state, and ``hybrid.switch`` decides the new mode (lock, Karnopp reversal, breakaway).
Integration also restarts at every corner of the driver's pedal and throttle history.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import Radau
from scipy.linalg import LinAlgWarning
from scipy.linalg.lapack import get_lapack_funcs
from scipy.optimize import brentq

from clutch_judder.errors import SimulationError
from clutch_judder.model import driveline as dv
from clutch_judder.solve import hybrid
from clutch_judder.solve.trajectory import SolverStats, Trajectory

# Scale of each state's absolute tolerance: its typical magnitude (angles rad, speeds rad/s,
# axial positions m, fuel fraction, energies J), except the axial rates [m/s]. Scaled by
# their magnitude (1e-2 m/s) the error estimator resolved the chain's 100-850 Hz transients
# to 1e-10 m/s and spent 60 % of the steps on them, although such a rate error makes a
# fraction of a micro-newton through the chain's dampers (<= 2000 N s/m); scaled by 1 m/s
# the damper force of a rate error stays below the clamp load's own tolerance (rtol F_n)
# and the scores of the benchmark engagements at rtol 1e-6 to 1e-9 move by < 6e-7 relative
# (3.5e-5 at rtol 1e-5, where the solver is itself 1e-4 off; bench/README.md).
# The thermal nodes [degC] are scaled by 100 K (atol 1e-6 K here at atol 1e-8, 1e-4 K in the
# fast solver: far below any temperature mu could resolve), the heat lost to ambient like
# the energies [J].
STATE_SCALE = np.array(
    [1.0] * 7 + [100.0] * 7 + [1e-2, 1.0, 1e-3, 1.0, 1e-4, 1.0] + [1.0] + [1.0, 1.0] + [1e3] * 7
    + [100.0] * dv.N_NODES + [1e3])
assert STATE_SCALE.size == dv.N_STATES
# Forward-difference step of the Jacobian, relative to max(|y|, STATE_SCALE).
JAC_REL_STEP = float(np.sqrt(np.finfo(float).eps))
MAX_STEPS = 2_000_000


# LAPACK's LU factorisation and solve, real and complex: the routines scipy.linalg's
# lu_factor / lu_solve call, without their per-call argument checks (~15 us of ~16 us for a
# 26-state solve, and Radau solves twice per Newton iteration).
_LAPACK_LU = {dtype: get_lapack_funcs(("getrf", "getrs"), (np.zeros(1, dtype),))
              for dtype in (np.float64, np.complex128)}


def _use_direct_lapack(solver: Radau) -> None:
    """Give a dense-Jacobian ``Radau`` LU routines that call LAPACK directly.

    Same factorisation and solve as scipy's own ``lu_factor``/``lu_solve`` (bit-identical
    steps); the finiteness check moves to the factorisation, since Radau already checks the
    stage derivatives it solves for. If scipy renames these attributes this does nothing.
    """
    def lu(a):
        solver.nlu += 1
        if not np.isfinite(a).all():
            raise ValueError("array must not contain infs or NaNs")
        getrf, getrs = _LAPACK_LU[a.dtype.type]
        lu_piv, piv, info = getrf(a, overwrite_a=True)
        if info < 0:
            raise ValueError(f"illegal value in {-info}th argument of internal getrf")
        if info > 0:
            warnings.warn(f"Diagonal number {info} is exactly zero. Singular matrix.",
                          LinAlgWarning, stacklevel=2)
        return lu_piv, piv, getrs

    def solve_lu(lu_piv_getrs, b):
        lu_piv, piv, getrs = lu_piv_getrs
        return getrs(lu_piv, piv, b, overwrite_b=True)[0]

    if hasattr(solver, "solve_lu") and isinstance(solver.J, np.ndarray):
        solver.lu, solver.solve_lu = lu, solve_lu


def column_groups(pattern: np.ndarray) -> np.ndarray:
    """Greedy colouring of a sparsity pattern's columns: no two columns of a group share a row.

    Returns the group of each column, -1 for a column with no entries (never differenced).
    """
    groups = np.full(pattern.shape[1], -1)
    rows_taken: list[np.ndarray] = []
    for j in range(pattern.shape[1]):
        col = pattern[:, j]
        if not col.any():
            continue
        for g, taken in enumerate(rows_taken):
            if not (taken & col).any():
                groups[j] = g
                taken |= col
                break
        else:
            groups[j] = len(rows_taken)
            rows_taken.append(col.copy())
    return groups


class GroupedJacobian:
    """Dense forward-difference Jacobian that perturbs structurally independent columns at once.

    ``jacobian_sparsity`` lets one RHS call difference a whole group of columns (10 groups
    for 26 states, and none for the energy integrals, which feed nothing), where scipy's
    dense differencing spends one call per column plus refinements. The step of column j
    is ``JAC_REL_STEP * max(|y_j|, scale_j)``. ``n_calls`` counts the RHS calls.
    """

    def __init__(self, fun, pattern: np.ndarray, scale: np.ndarray):
        self.fun, self.scale = fun, np.asarray(scale, dtype=float)
        self.groups = column_groups(pattern)
        self.n_groups = int(self.groups.max()) + 1
        self.used = self.groups >= 0
        self.mask = pattern & self.used[None, :]
        self.n_calls = 0

    def __call__(self, t, y):
        y = np.asarray(y, dtype=float)
        f0 = self.fun(t, y)
        step = JAC_REL_STEP * np.maximum(np.abs(y), self.scale)
        step = np.where(self.used, (y + step) - y, 1.0)  # the step actually representable
        diffs = np.empty((y.size, self.n_groups))
        for g in range(self.n_groups):
            y_g = y + np.where(self.groups == g, step, 0.0)
            diffs[:, g] = self.fun(t, y_g) - f0
        self.n_calls += self.n_groups + 1
        jac = diffs[:, np.maximum(self.groups, 0)] / step[None, :]
        return np.where(self.mask, jac, 0.0)


class _Samples:
    """The output grid being filled: states, mode, direction and offset per sample."""

    def __init__(self, t_out: np.ndarray):
        self.t_out = t_out
        self.k = 0
        n = len(t_out)
        self.y = np.empty((n, dv.N_STATES))
        self.mode = np.empty(n, dtype=np.int8)
        self.direction = np.empty(n)
        self.offset = np.zeros(n)

    def pending(self, upto: float) -> bool:
        """Whether an output sample lies at or before ``upto`` [s]."""
        return self.k < len(self.t_out) and self.t_out[self.k] <= upto

    def emit(self, upto: float, interp, inclusive: bool, phase: hybrid.Phase) -> None:
        """Fill the samples before ``upto`` (and at it, if ``inclusive``) from ``interp(t)``."""
        t_out, n = self.t_out, len(self.t_out)
        while self.k < n and (t_out[self.k] < upto or (inclusive and t_out[self.k] == upto)):
            k = self.k
            self.y[k] = interp(t_out[k])
            self.mode[k], self.direction[k], self.offset[k] = phase.mode, phase.direction, \
                phase.offset
            self.k += 1

    def trajectory(self, model, y, switches, stats) -> Trajectory:
        """The filled samples as a ``Trajectory``, the disc slots of stuck samples written."""
        stuck = self.mode == dv.STUCK  # frozen disc slots: the disc moves with the engine
        self.y[stuck, dv.TH + 1] = self.y[stuck, dv.TH] + self.offset[stuck]
        self.y[stuck, dv.W + 1] = self.y[stuck, dv.W]
        return Trajectory(t=np.asarray(self.t_out, dtype=float), y=self.y, mode=self.mode,
                          direction=self.direction, switches=switches, stats=stats,
                          final_energy_j=dv.mechanical_energy(y, model.driveline, dv.SLIP, 0.0),
                          final_y=y)


def _checked_step(solver: Radau, stats: SolverStats) -> None:
    """One Radau step; a failed or diverged step, or too many steps, is a SimulationError."""
    # An overflow inside a trial step (a diverging Newton iterate) is not an error by
    # itself: Radau rejects the step and retries smaller. A real divergence is caught by
    # the finite-state check below.
    with np.errstate(over="ignore"):
        message = solver.step()
    stats.n_steps += 1
    if solver.status == "failed":
        raise SimulationError(f"integration failed at t = {solver.t:.6f} s: {message}")
    if stats.n_steps > MAX_STEPS:
        raise SimulationError(f"more than {MAX_STEPS} steps by t = {solver.t:.4f} s")
    if not np.all(np.isfinite(solver.y)):
        raise SimulationError(f"state diverged at t = {solver.t:.6f} s")


def _add_counts(stats: SolverStats, solver: Radau, jac: GroupedJacobian) -> None:
    stats.n_rhs += solver.nfev
    stats.n_jac += solver.njev
    stats.n_rhs_jac += jac.n_calls
    stats.n_lu += solver.nlu


@dataclass
class _Run:
    """What the segments of one integration share."""

    model: dv.Model
    driver: object
    samples: _Samples
    rtol: float
    atol: np.ndarray
    pattern: np.ndarray
    switches: list = field(default_factory=list)
    stats: SolverStats = field(default_factory=SolverStats)


def _segment(run: _Run, phase: hybrid.Phase, t: float, y: np.ndarray, t_corner: float):
    """Integrate from (t, y) to ``t_corner`` or the first switch; return the new (t, y)."""
    model, driver, samples, switches, stats = run.model, run.driver, run.samples, \
        run.switches, run.stats
    fun = lambda tt, yy: dv.rhs(tt, yy, model, driver, *phase.args())  # noqa: E731
    g = hybrid.switching_function(model, driver, phase)
    jac = GroupedJacobian(fun, run.pattern, STATE_SCALE)
    solver = Radau(fun, t, y, t_corner, rtol=run.rtol, atol=run.atol, jac=jac)
    _use_direct_lapack(solver)
    stats.n_restarts += 1
    g_old = g(t, y)
    while solver.status == "running":
        _checked_step(solver, stats)
        t_new, y_new = solver.t, solver.y
        g_new = g(t_new, y_new)
        hybrid.check_departure(g_old, g_new, solver.t_old)
        if g_old > 0.0 and g_new <= 0.0:
            dense = solver.dense_output()
            t_ev = t_new if g_new == 0.0 else brentq(
                lambda s: g(s, dense(s)), solver.t_old, t_new, xtol=hybrid.EVENT_XTOL_S)
            samples.emit(t_ev, dense, False, phase)
            y_ev = np.array(dense(t_ev))
            hybrid.record_switch(switches, t_ev,
                                 hybrid.switch(t_ev, y_ev, model, driver, phase, stats))
            _add_counts(stats, solver, jac)
            return t_ev, y_ev
        if samples.pending(t_new):
            samples.emit(t_new, solver.dense_output(), True, phase)
        g_old = g_new
    _add_counts(stats, solver, jac)
    return solver.t, np.array(solver.y)


def integrate(model, driver, y0, t_end_s: float, t_out: np.ndarray, rtol: float,
              atol: float) -> Trajectory:
    """Integrate one engagement from ``y0`` at t = 0 to ``t_end_s``.

    Args:
        model: a ``driveline.Model``; driver: a ``DriverProfile``;
        y0: initial state (slipping); t_out: increasing output times [s] within [0, t_end];
        rtol: relative tolerance; atol: absolute tolerance for a state of unit magnitude
            (scaled per state by ``STATE_SCALE``).
    """
    phase, samples = hybrid.Phase(), _Samples(t_out)
    run = _Run(model, driver, samples, rtol, atol * STATE_SCALE,
               dv.jacobian_sparsity(model.forcing.active, dv.reads_temperature(model)))
    t, y = 0.0, np.array(y0, dtype=float)
    samples.emit(0.0, lambda _t: y, True, phase)
    for t_corner in hybrid.segment_ends(driver, t_end_s):
        while t < t_corner:
            t, y = _segment(run, phase, t, y, t_corner)
    hybrid.lock_disc_slots(y, phase)
    return samples.trajectory(model, y, run.switches, run.stats)
