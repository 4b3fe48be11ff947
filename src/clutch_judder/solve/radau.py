"""The compiled Radau IIA per engagement segment: from one state to the end or the first switch
of the clutch mode, with event location and output sampling (``fast.py`` loops over segments).

Each step is ``radau_step.take_step``. After each accepted step the mode's switching function
(``compiled_model.switching_value``) is checked; a sign change from positive to non-positive
is located on the step's collocation polynomial by the Illinois method to ``EVENT_XTOL_S``
[s] and the segment ends there. Output samples inside the step are taken from the same
polynomial, with their signals.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import njit

from clutch_judder.model import driveline as dv
from clutch_judder.solve import compiled_model as cm
from clutch_judder.solve.compile_cache import drop_stale_cache
from clutch_judder.solve.hybrid import EVENT_XTOL_S
from clutch_judder.solve.radau_blocks import N
from clutch_judder.solve.radau_step import (CURRENT_JAC, EPS, ERR_OLD, H_ABS, H_ABS_OLD, N_RHS,
                                            N_STEPS, SIG, all_finite, dense_value, initial_step,
                                            jacobian, new_work, take_step)
from clutch_judder.solve.reference import STATE_SCALE

MAX_EVENT_ITERATIONS = 200
# statuses returned by integrate_segment
DONE, EVENT, STEP_TOO_SMALL, DIVERGED, BAD_SWITCH, TOO_MANY_STEPS = 0, 1, -1, -2, -3, -4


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
def _start(t0, y0, t_end, m, disc, rtol, atol, counts, plan):
    """A fresh stepper at (t0, y0): f, Jacobian, first step size (scipy's ``Radau.__init__``)."""
    work = new_work(plan)
    sc, jac, f, scratch, coupling = work[0], work[1], work[8], work[10], work[11]
    cm.evaluate(t0, y0, m, disc[0], disc[1], disc[2], f, scratch[SIG])
    counts[N_RHS] += 1
    jacobian(t0, y0, f, m, disc, STATE_SCALE, jac, counts, scratch, coupling, plan)
    sc[H_ABS] = initial_step(t0, y0, f, t_end, m, disc, rtol, atol, counts)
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
        t_new = take_step(t, y, t_end, m, disc, rtol, atol, newton_tol, work, counts, y_new)
        counts[N_STEPS] += 1
        if math.isnan(t_new):
            y_end[:] = y
            return STEP_TOO_SMALL, t, k
        if counts[N_STEPS] > max_steps:
            return TOO_MANY_STEPS, t_new, k
        if not all_finite(y_new):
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


drop_stale_cache(sys.modules[__name__], integrate_segment)   # the files of BAKED_MODULES
