"""The fast engagement solver: the compiled Radau stepper of ``solve/radau.py`` per segment.

Python is entered once per segment (between two driver corners or stick-slip switches), not
per step: ``radau.integrate_segment`` steps the compiled model (``solve/compiled_model.py``)
until the segment's end or the first sign change of the mode's switching function, which it
locates on the step's collocation polynomial, and fills the output samples with their
signals on the way. At a switch, ``hybrid.switch`` (the same decision as the reference
solver's, on the Python model) sets the new mode; after lock-up the disc's slots are not
integrated, so the slip is exactly zero.

Tolerances: ``RTOL`` with atol = ``RTOL * ATOL_PER_RTOL`` scaled per state by the
reference's ``STATE_SCALE``. The agreement targets (1 % amplitude, 0.05 Hz, 1 ms lock-up,
5 % growth rate) are met with a wide margin at this setting (bench/README.md).
"""

from __future__ import annotations

import functools

import numpy as np

from clutch_judder.errors import SimulationError
from clutch_judder.model import driveline as dv
from clutch_judder.solve import compiled_model as cm
from clutch_judder.solve import hybrid, radau, radau_step
from clutch_judder.solve.packed import pack_model
from clutch_judder.solve.reference import MAX_STEPS, STATE_SCALE
from clutch_judder.solve.trajectory import SolverStats, Trajectory

RTOL = 1e-5
ATOL_PER_RTOL = 0.1          # the reference's default ratio (atol 1e-8 at rtol 1e-7)
SIGNAL_COLUMNS = dv.SIGNAL_NAMES + ("pedal_travel", "throttle")
_FAILURES = {
    radau.STEP_TOO_SMALL: "integration failed at t = {t:.6f} s: step size below the "
                          "resolution of t",
    radau.DIVERGED: "state diverged at t = {t:.6f} s",
    radau.BAD_SWITCH: "inconsistent stick-slip switch at t = {t:.6f} s (slip moved against "
                      "the direction chosen for it)",
    radau.TOO_MANY_STEPS: f"more than {MAX_STEPS} steps by t = {{t:.4f}} s",
}


class _Output:
    """The output grid and its arrays, filled by the compiled segments."""

    def __init__(self, t_out: np.ndarray):
        n = len(t_out)
        self.t = np.ascontiguousarray(t_out, dtype=float)
        self.y = np.empty((n, dv.N_STATES))
        self.sig = np.empty((n, cm.N_OUTPUT_SIGNALS))
        self.mode = np.empty(n, dtype=np.int8)
        self.direction = np.empty(n)
        self.k = 0

    def arrays(self):
        return self.t, self.y, self.sig

    def mark(self, k_new: int, phase: hybrid.Phase) -> None:
        """Record the mode of the samples just filled."""
        self.mode[self.k:k_new], self.direction[self.k:k_new] = phase.mode, phase.direction
        self.k = k_new


@functools.lru_cache(maxsize=None)
def _jacobian_plan(forced: bool, heated: bool):
    """The grouped Jacobian differencing for the model's sparsity (``jacobian_sparsity``)."""
    return radau_step.jacobian_plan(dv.jacobian_sparsity(forced, heated))


def _disc(phase: hybrid.Phase) -> tuple[int, float, float]:
    return int(phase.mode), float(phase.offset), float(phase.direction)


def _initial_samples(m, y0: np.ndarray, out: _Output, phase: hybrid.Phase) -> None:
    k = 0
    while k < len(out.t) and out.t[k] <= 0.0:
        radau.sample(out.t[k], y0, m, _disc(phase), out.y[k], out.sig[k])
        k += 1
    out.mark(k, phase)


def integrate(model: dv.Model, driver, y0, t_end_s: float, t_out: np.ndarray,
              rtol: float | None = None) -> Trajectory:
    """Integrate one engagement from ``y0`` at t = 0 to ``t_end_s`` (see the module doc).

    ``rtol`` defaults to ``RTOL`` (read at call time, so a benchmark can vary it).
    """
    rtol = RTOL if rtol is None else rtol
    m = pack_model(model, driver)
    plan = _jacobian_plan(model.forcing.active, dv.reads_temperature(model))
    phase, stats, switches, out = hybrid.Phase(), SolverStats(), [], _Output(t_out)
    tol = (float(rtol), rtol * ATOL_PER_RTOL * STATE_SCALE)
    counts = np.zeros(5, dtype=np.int64)
    t, y, y_end = 0.0, np.array(y0, dtype=float), np.empty(dv.N_STATES)
    _initial_samples(m, y, out, phase)
    for t_corner in hybrid.segment_ends(driver, t_end_s):
        while t < t_corner:
            status, t, k = radau.integrate_segment(m, _disc(phase), t, y, t_corner, tol,
                                                   out.arrays(), out.k, counts, MAX_STEPS,
                                                   y_end, plan)
            out.mark(k, phase)
            stats.n_restarts += 1
            if status < 0:
                raise SimulationError(_FAILURES[status].format(t=t))
            y = y_end.copy()
            if status == radau.EVENT:
                hybrid.record_switch(switches, t,
                                     hybrid.switch(t, y, model, driver, phase, stats))
    hybrid.lock_disc_slots(y, phase)
    stats.n_steps, stats.n_rhs, stats.n_jac, stats.n_lu, stats.n_rhs_jac = \
        (int(c) for c in counts)
    return Trajectory(t=out.t, y=out.y, mode=out.mode, direction=out.direction,
                      switches=switches, stats=stats,
                      final_energy_j=dv.mechanical_energy(y, model.driveline, dv.SLIP, 0.0),
                      final_y=y, signals=dict(zip(SIGNAL_COLUMNS, out.sig.T)))

