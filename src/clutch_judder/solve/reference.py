"""Reference integration of one engagement: stiff implicit steps, exact stick-slip switching.

scipy's ``Radau`` (implicit Runge-Kutta, order 5, L-stable: the axial chain's modes sit at
100-700 Hz while the judder mode is at 7 Hz) is stepped by hand. After every step the mode's
switching function is checked; on a sign change the switching instant is found by Brent's
method on the step's dense output (to 1e-12 s), the state there becomes the new initial
state, and the model changes its degrees of freedom:

- slipping -> stuck when the slip speed reaches zero and the torque needed to keep the disc
  with the engine is within the static capacity ``n mu_s F_n R``; otherwise the slip goes on
  in the direction of that torque (Karnopp), reversing or grazing zero;
- stuck -> slipping when the torque needed exceeds the capacity (clamp load falling, torque
  rising); the slip starts in the direction of that torque.

Integration also restarts at every corner of the driver's pedal and throttle history, so no
step straddles a discontinuity of the inputs.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import Radau
from scipy.linalg import LinAlgWarning
from scipy.linalg.lapack import get_lapack_funcs
from scipy.optimize import brentq

from clutch_judder.errors import SimulationError
from clutch_judder.physics import driveline as dv

# Scale of each state's absolute tolerance: its typical magnitude (angles rad, speeds rad/s,
# axial positions m, fuel fraction, energies J), except the axial rates [m/s]. Scaled by
# their magnitude (1e-2 m/s) the error estimator resolved the chain's 100-850 Hz transients
# to 1e-10 m/s and spent 60 % of the steps on them, although such a rate error makes a
# fraction of a micro-newton through the chain's dampers (<= 2000 N s/m); scaled by 1 m/s
# the damper force of a rate error stays below the clamp load's own tolerance (rtol F_n)
# and the scores of the benchmark engagements at rtol 1e-6 to 1e-9 move by < 6e-7 relative
# (3.5e-5 at rtol 1e-5, where the solver is itself 1e-4 off; bench/README.md).
STATE_SCALE = np.array(
    [1.0] * 7 + [100.0] * 7 + [1e-2, 1.0, 1e-3, 1.0, 1e-4, 1.0] + [1.0] + [1e3] * 5)
# Forward-difference step of the Jacobian, relative to max(|y|, STATE_SCALE).
JAC_REL_STEP = float(np.sqrt(np.finfo(float).eps))
MAX_SWITCHES = 500          # more mode switches than this in one run is chatter: give up
MAX_STEPS = 2_000_000
EVENT_XTOL_S = 1e-12


@dataclass
class SolverStats:
    """Counts of one integration."""

    n_steps: int = 0
    n_rhs: int = 0
    n_jac: int = 0
    n_lu: int = 0
    n_events: int = 0
    n_lock: int = 0
    n_break: int = 0
    n_reverse: int = 0
    n_restarts: int = 0
    n_rhs_jac: int = 0          # RHS calls spent on Jacobians (not in n_rhs)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Trajectory:
    """Samples of the solution on the output grid, with the clutch mode at each sample."""

    t: np.ndarray
    y: np.ndarray                 # (n_samples, N_STATES), disc slots valid in both modes
    mode: np.ndarray              # SLIP / STUCK per sample
    direction: np.ndarray         # slip direction per sample
    switches: list = field(default_factory=list)   # (t, kind) with kind lock/break/reverse
    stats: SolverStats = field(default_factory=SolverStats)
    final_energy_j: float = 0.0   # mechanical energy at the end (for the balance)
    final_y: np.ndarray | None = None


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


class _Phase:
    """The discrete state of the clutch: mode, slip direction, locked angle offset."""

    def __init__(self):
        self.mode = dv.SLIP
        self.direction = 1.0
        self.offset = 0.0

    def args(self):
        return self.mode, self.offset, self.direction


def _switching_function(model, driver, phase: _Phase):
    """g(t, y): slip speed times direction while slipping; spare capacity while stuck."""
    dl = model.driveline
    if phase.mode == dv.SLIP:
        return lambda t, y: phase.direction * (y[dv.W] - y[dv.W + 1])

    def spare_capacity(t, y):
        _, sig = dv.evaluate(t, y, model, driver, *phase.args())
        capacity = dl.faces * model.mu_static * sig[3] * dl.radius_m
        return capacity - abs(sig[1])

    return spare_capacity


def _switch(t, y, model, driver, phase: _Phase, stats: SolverStats) -> str:
    """Apply the mode change at a located switching instant; return its kind."""
    dl = model.driveline
    stats.n_events += 1
    if phase.mode == dv.SLIP:
        offset = y[dv.TH + 1] - y[dv.TH]
        _, sig = dv.evaluate(t, y, model, driver, dv.STUCK, offset, phase.direction)
        capacity = dl.faces * model.mu_static * sig[3] * dl.radius_m
        if abs(sig[1]) <= capacity:
            phase.mode, phase.offset = dv.STUCK, offset
            y[dv.W + 1] = y[dv.W]
            stats.n_lock += 1
            return "lock"
        # Karnopp: the slip goes on in the direction of the torque the disc would need
        direction = math.copysign(1.0, sig[1])
        if direction == phase.direction:
            return "graze"          # touched zero slip and slips on the same way
        phase.direction = direction
        stats.n_reverse += 1
        return "reverse"
    _, sig = dv.evaluate(t, y, model, driver, *phase.args())
    y[dv.TH + 1] = y[dv.TH] + phase.offset
    y[dv.W + 1] = y[dv.W]
    phase.mode = dv.SLIP
    phase.direction = math.copysign(1.0, sig[1]) if sig[1] != 0.0 else 1.0
    stats.n_break += 1
    return "break"


def integrate(model, driver, y0, t_end_s: float, t_out: np.ndarray, rtol: float,
              atol: float) -> Trajectory:
    """Integrate one engagement from ``y0`` at t = 0 to ``t_end_s``.

    Args:
        model: a ``driveline.Model``; driver: a ``DriverProfile``;
        y0: initial state (slipping); t_out: increasing output times [s] within [0, t_end];
        rtol: relative tolerance; atol: absolute tolerance for a state of unit magnitude
            (scaled per state by ``STATE_SCALE``).
    """
    phase, stats = _Phase(), SolverStats()
    atol_vec = atol * STATE_SCALE
    pattern = dv.jacobian_sparsity()
    corners = [c for c in driver.breakpoints_s() if 0.0 < c < t_end_s] + [t_end_s]
    n_out = len(t_out)
    ys = np.empty((n_out, dv.N_STATES))
    modes = np.empty(n_out, dtype=np.int8)
    dirs = np.empty(n_out)
    offsets = np.zeros(n_out)
    switches = []
    k_out = 0
    t, y = 0.0, np.array(y0, dtype=float)

    def emit(upto, interp, inclusive):
        nonlocal k_out
        while k_out < n_out and (t_out[k_out] < upto or (inclusive and t_out[k_out] == upto)):
            ys[k_out] = interp(t_out[k_out])
            modes[k_out], dirs[k_out], offsets[k_out] = phase.mode, phase.direction, phase.offset
            k_out += 1

    while k_out < n_out and t_out[k_out] <= 0.0:
        emit(0.0, lambda _t: y, inclusive=True)
    for t_corner in corners:
        while t < t_corner:
            fun = lambda tt, yy: dv.rhs(tt, yy, model, driver, *phase.args())  # noqa: E731
            g = _switching_function(model, driver, phase)
            jac = GroupedJacobian(fun, pattern, STATE_SCALE)
            solver = Radau(fun, t, y, t_corner, rtol=rtol, atol=atol_vec, jac=jac)
            _use_direct_lapack(solver)
            stats.n_restarts += 1
            g_old = g(t, y)
            switched = False
            while solver.status == "running":
                # An overflow inside a trial step (a diverging Newton iterate) is not an error
                # by itself: Radau rejects the step and retries smaller. A real divergence is
                # caught by the finite-state check below.
                with np.errstate(over="ignore"):
                    message = solver.step()
                stats.n_steps += 1
                if solver.status == "failed":
                    raise SimulationError(f"integration failed at t = {solver.t:.6f} s: {message}")
                if stats.n_steps > MAX_STEPS:
                    raise SimulationError(f"more than {MAX_STEPS} steps by t = {solver.t:.4f} s")
                t_new, y_new = solver.t, solver.y
                if not np.all(np.isfinite(y_new)):
                    raise SimulationError(f"state diverged at t = {t_new:.6f} s")
                g_new = g(t_new, y_new)
                if g_old == 0.0 and g_new < 0.0:
                    # Right after a switch the switching function starts at zero and must
                    # rise; if it falls, the slip started against its own friction torque.
                    raise SimulationError(
                        f"inconsistent stick-slip switch at t = {solver.t_old:.6f} s "
                        f"(slip moved against the direction chosen for it)")
                if g_old > 0.0 and g_new <= 0.0:
                    dense = solver.dense_output()
                    t_ev = t_new if g_new == 0.0 else brentq(
                        lambda s: g(s, dense(s)), solver.t_old, t_new, xtol=EVENT_XTOL_S)
                    emit(t_ev, dense, inclusive=False)
                    t, y = t_ev, np.array(dense(t_ev))
                    switches.append((t, _switch(t, y, model, driver, phase, stats)))
                    if len(switches) > MAX_SWITCHES:
                        raise SimulationError(
                            f"clutch chatter: more than {MAX_SWITCHES} stick-slip switches "
                            f"by t = {t:.4f} s")
                    switched = True
                    break
                if k_out < n_out and t_out[k_out] <= t_new:
                    emit(t_new, solver.dense_output(), inclusive=True)
                g_old = g_new
            stats.n_rhs += solver.nfev
            stats.n_jac += solver.njev
            stats.n_rhs_jac += jac.n_calls
            stats.n_lu += solver.nlu
            if not switched:
                t, y = solver.t, np.array(solver.y)
    if phase.mode == dv.STUCK:
        y[dv.TH + 1], y[dv.W + 1] = y[dv.TH] + phase.offset, y[dv.W]
    stuck = modes == dv.STUCK  # frozen disc slots: the disc moves with the engine
    ys[stuck, dv.TH + 1] = ys[stuck, dv.TH] + offsets[stuck]
    ys[stuck, dv.W + 1] = ys[stuck, dv.W]
    return Trajectory(t=np.asarray(t_out, dtype=float), y=ys, mode=modes, direction=dirs,
                      switches=switches, stats=stats,
                      final_energy_j=dv.mechanical_energy(y, model.driveline, dv.SLIP, 0.0),
                      final_y=y)
