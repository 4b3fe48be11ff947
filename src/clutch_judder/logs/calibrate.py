"""Calibrating a vehicle to measured launches: the judder mode's frequency and damping,
and the clutch's torque capacity, fitted by a small declared set of vehicle parameters.

``PARAMETERS`` declares what may change and what each one fits:

* ``calibration.post_gearbox_stiffness_factor`` -> the judder frequency
  (``dominant_frequency_hz``): it scales the stiffnesses behind the gearbox, which set the
  first elastic mode of the slipping driveline;
* ``damping.modal_damping_ratio`` -> the envelope's growth rate (``growth_rate_1_s``, which
  is -zeta omega of the judder mode: the driveline's own damping plus eq. 5's friction term);
* ``actuation.clamp_load_nominal`` -> the lock-up time (``lockup_time_s``), only when the
  replayed lock-up misses the measured one by more than ``LOCKUP_TOLERANCE_S``: the clamp
  load sets the torque capacity, and so when the clutch can hold the engine.

Each iteration replays every log (``logs.replay``: the model driven by the log's pedal and
throttle) with the current values and takes the mean residual, measured - simulated, of
each target over the logs. The frequency and damping steps come from the linear analysis
(``model.linear.assess_judder`` at each replay's operating point): the value whose linear
mode moves by the residual (``brentq`` on the linear model, cheap and monotonic), so that
the offset between the linear mode and the simulated fit cancels; the capacity step is a
secant on the simulated lock-up times, taken once the mode is within its tolerances and
alone (the lock-up depends on the mode too; a secant only across clamp-load changes sees
the clamp load's effect alone). The simulation then confirms: iteration stops when
every residual is within its tolerance, or after ``MAX_ITERATIONS``.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from clutch_judder.errors import InputError
from clutch_judder.inputs.files import parse_toml
from clutch_judder.logs.reading import MeasuredLog
from clutch_judder.logs.replay import Replay, replay, window_mean_torque_nm
from clutch_judder.model.driveline import build_driveline
from clutch_judder.model.linear import assess_judder
from clutch_judder.model.vehicle import load_vehicle_text

MAX_ITERATIONS = 10
FREQUENCY_TOLERANCE_HZ = 0.02
GROWTH_TOLERANCE_1_S = 0.1
LOCKUP_TOLERANCE_S = 0.01
CAPACITY_PROBE = 1.05        # first secant step of the clamp load: +5 %


@dataclass(frozen=True)
class Parameter:
    """A vehicle entry the calibration may change: key, the results column it fits, and the
    bracket [lower, upper] of values searched: factors of the current value if
    ``relative``, else absolute (in the file's unit)."""

    key: str
    target: str
    bracket: tuple[float, float]
    relative: bool = True

    def bounds(self, now: float) -> tuple[float, float]:
        """The search bracket around the current value ``now``."""
        if not self.relative:
            return self.bracket
        return self.bracket[0] * now, self.bracket[1] * now


PARAMETERS = (
    Parameter("calibration.post_gearbox_stiffness_factor", "dominant_frequency_hz",
              (0.2, 5.0)),
    # a modal damping ratio: 0 to 0.5, far beyond a driveline's 2-8 % either way
    Parameter("damping.modal_damping_ratio", "growth_rate_1_s", (0.0, 0.5), relative=False),
    Parameter("actuation.clamp_load_nominal", "lockup_time_s", (0.5, 2.0)),
)


@dataclass(frozen=True)
class Calibration:
    """The fitted values (by key, SI), the prior ones, the replays of the prior and of the
    calibrated vehicle (one per log), the measured rows, and the iterations made."""

    values: dict
    prior: dict
    prior_replays: tuple[Replay, ...]
    replays: tuple[Replay, ...]
    measured: tuple[dict, ...]
    iterations: int
    converged: bool

    def residuals(self, target: str, replays=None) -> list[float]:
        """measured - simulated of ``target`` per log (the calibrated replays by default)."""
        return [m[target] - r.row[target]
                for m, r in zip(self.measured, replays or self.replays)]


def _mean_residual(measured, replays, target: str) -> float:
    values = [m[target] - r.row[target] for m, r in zip(measured, replays)]
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def _linear_value(vehicle_text, source, values: dict, key: str, x: float, reps, quantity):
    """Mean over the replays' operating points of the linear mode's frequency [Hz] or
    decay rate -zeta omega [1/s] with ``key`` set to ``x``."""
    vehicle = load_vehicle_text(vehicle_text, source, {**values, key: x})
    dl = build_driveline(vehicle.parameters)
    out = []
    for r in reps:
        mode = assess_judder(dl, r.linear.dmu_dv_s_m, r.linear.clamp_load_n,
                             window_mean_torque_nm(r.engagement, r.row))
        out.append(mode.frequency_hz if quantity == "frequency"
                   else -mode.damping_ratio * 2.0 * math.pi * mode.frequency_hz)
    return float(np.mean(out))


def linear_step(vehicle_text, source, values: dict, parameter: Parameter, reps,
                residual: float) -> float:
    """The value of ``parameter`` whose linear mode is the current one moved by ``residual``."""
    quantity = "frequency" if parameter.target == "dominant_frequency_hz" else "growth"
    now = values[parameter.key]
    f = lambda x: _linear_value(vehicle_text, source, values, parameter.key, x, reps,  # noqa: E731
                                quantity)
    goal = f(now) + residual
    lo, hi = parameter.bounds(now)
    if (f(lo) - goal) * (f(hi) - goal) > 0:
        raise InputError(source, parameter.key, f"no value in [{lo:.4g}, {hi:.4g}] moves the "
                         f"linear judder mode by {residual:+.3g} (the log and the model are too "
                         "far apart to calibrate by this parameter)")
    return float(brentq(lambda x: f(x) - goal, lo, hi, xtol=1e-6 * max(abs(now), 1e-3)))


def _replays(logs, vehicle_text, source, values, law, solver):
    vehicle = load_vehicle_text(vehicle_text, source, dict(values))
    return tuple(replay(log, vehicle, law, solver) for log in logs)


def calibrate(logs: list[MeasuredLog], measured: list[dict], vehicle_text: str, source,
              law, solver: str = "fast") -> Calibration:
    """Fit ``PARAMETERS`` to the measured rows of ``logs`` (module doc)."""
    values = {p.key: float(file_entry(vehicle_text, source, p.key)["value"])
              for p in PARAMETERS}
    prior = dict(values)
    reps = first = _replays(logs, vehicle_text, source, values, law, solver)
    probe = None
    for iteration in range(1, MAX_ITERATIONS + 1):
        lock_r, freq_r, growth_r = _residuals(measured, reps)
        if _converged(lock_r, freq_r, growth_r):
            return Calibration(values, prior, first, reps, tuple(measured), iteration - 1, True)
        new = dict(values)
        mode_off = not (abs(freq_r) <= FREQUENCY_TOLERANCE_HZ
                        and abs(growth_r) <= GROWTH_TOLERANCE_1_S)
        if mode_off:                 # the mode first: the lock-up depends on it too
            for parameter, residual in ((PARAMETERS[0], freq_r), (PARAMETERS[1], growth_r)):
                if math.isfinite(residual):
                    new[parameter.key] = linear_step(vehicle_text, source, values, parameter,
                                                     reps, residual)
            probe = None             # a secant only across clamp-load changes alone
        else:
            step, probe = _capacity_step(values[PARAMETERS[2].key], lock_r, probe)
            new[PARAMETERS[2].key] = _loadable(vehicle_text, source, values, PARAMETERS[2].key,
                                               step)
        values = new
        reps = _replays(logs, vehicle_text, source, values, law, solver)
    # the last step's replays are judged too: a fit that converges on it has converged
    return Calibration(values, prior, first, reps, tuple(measured), MAX_ITERATIONS,
                       _converged(*_residuals(measured, reps)))


def _residuals(measured: list[dict], reps) -> tuple[float, float, float]:
    """Mean (lock-up [s], frequency [Hz], growth [1/s]) residuals of the replays."""
    return tuple(_mean_residual(measured, reps, name) for name in
                 ("lockup_time_s", "dominant_frequency_hz", "growth_rate_1_s"))


def _converged(lock_r: float, freq_r: float, growth_r: float) -> bool:
    """Every residual within its tolerance (a lock-up residual NaN: no lock-up to fit)."""
    return (abs(freq_r) <= FREQUENCY_TOLERANCE_HZ and abs(growth_r) <= GROWTH_TOLERANCE_1_S
            and not abs(lock_r) > LOCKUP_TOLERANCE_S)


def _loadable(vehicle_text, source, values: dict, key: str, x: float) -> float:
    """``x``, or the value halfway back towards the current one (up to 8 times) while the
    vehicle file's checks refuse it (a clamp load beyond the cushion curve's last force)."""
    for _ in range(8):
        try:
            load_vehicle_text(vehicle_text, source, {**values, key: x})
            return x
        except InputError:
            x = 0.5 * (x + values[key])
    return values[key]


def _capacity_step(clamp_n: float, lock_residual_s: float, probe):
    """Next clamp load [N] from the lock-up residual (s): a +5 % probe first, then the
    secant through the last two (clamp load, residual) points. ``probe`` carries the last."""
    if probe is None:
        return clamp_n * CAPACITY_PROBE, (clamp_n, lock_residual_s)
    (c0, r0), (c1, r1) = probe, (clamp_n, lock_residual_s)
    step = c1 - r1 * (c1 - c0) / (r1 - r0) if r1 != r0 else c1 * CAPACITY_PROBE
    return float(min(max(step, 0.5 * c1), 2.0 * c1)), (c1, r1)


# --------------------------------------------------------------------------- the vehicle file

def toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's; non-ASCII kept as UTF-8)."""
    return json.dumps(text, ensure_ascii=False)


def fit_source(cal: Calibration, logs: list[MeasuredLog], parameter: Parameter) -> str:
    """The ``source`` of a fitted entry: the logs (name, sha256) and the fit's residuals."""
    names = ", ".join(f"{log.path.name} (sha256 {log.sha256})" for log in logs)
    residuals = ", ".join(f"{r:+.4g}" for r in cal.residuals(parameter.target))
    return (f"fitted by clutch-judder log calibrate to {len(logs)} measured launch(es): "
            f"{names}; target {parameter.target}, residuals measured - calibrated model "
            f"[{residuals}]")


def calibrated_text(vehicle_text: str, source, cal: Calibration, logs, notes: dict) -> str:
    """The vehicle file with each changed entry's value, source and note replaced (the
    value in the entry's own unit); every other line as it was."""
    text = vehicle_text
    for parameter in PARAMETERS:
        prior, value = cal.prior[parameter.key], cal.values[parameter.key]
        if value == prior:
            continue
        text = _replace_entry(text, source, parameter.key, value / prior,
                              fit_source(cal, logs, parameter), notes[parameter.key])
    return text


def _replace_entry(text: str, source, key: str, ratio: float, fitted: str, note: str) -> str:
    section, name = key.split(".")
    lines = text.splitlines(keepends=True)
    current = None
    for i, line in enumerate(lines):
        header = re.match(r"\s*\[([^\]]+)\]\s*$", line)
        if header:
            current = header.group(1).strip()
            continue
        entry = re.match(rf"\s*{re.escape(name)}\s*=\s*\{{\s*value\s*=\s*([^,]+),\s*unit\s*="
                         rf"\s*(\"[^\"]*\")", line)
        if current == section and entry:
            prior = float(entry.group(1))
            lines[i] = (f"{name} = {{ value = {prior * ratio:.6g}, unit = {entry.group(2)}, "
                        f"source = {toml_string(fitted)}, note = {toml_string(note)} }}\n")
            return "".join(lines)
    raise InputError(source, key, "the vehicle file has no one-line entry "
                     f"'{name} = {{ value = ..., unit = ... }}' under [{section}] to calibrate")


def file_entry(vehicle_text: str, source, key: str) -> dict:
    """The ``{value, unit, source, note}`` table of ``key`` as the vehicle file writes it
    (its value in the file's unit, which is also the unit of an override)."""
    section, name = key.split(".")
    entry = parse_toml(vehicle_text, source).get(section, {}).get(name)
    if not isinstance(entry, dict) or "value" not in entry:
        raise InputError(source, key, "missing from the vehicle file; calibration changes it")
    return entry


def prior_note(base_vehicle_text: str, source, key: str) -> str:
    """``prior value <v> <unit>; prior source: ...`` of an entry of the uncalibrated file."""
    entry = file_entry(base_vehicle_text, source, key)
    return (f"prior value {entry.get('value')} {entry.get('unit', '')}; prior source: "
            f"{entry.get('source', '(none)')}")
