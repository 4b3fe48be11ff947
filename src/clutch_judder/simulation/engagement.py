"""One clutch take-up: vehicle + friction curve + driver -> time histories and solver stats.

The vehicle starts at rest in first gear with the pedal held at the driver's initial travel,
the engine at its governed idle and the actuation chain in static equilibrium; the run
integrates the model of ``model.driveline`` with the solver that ``SimulationSettings.solver``
names in ``SOLVERS_BY_NAME``: ``"reference"`` (scipy's Radau on the Python right-hand side,
the oracle) or ``"fast"`` (compiled, solve/fast.py). Both return the same ``Trajectory``;
an unknown name is an error.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd

from clutch_judder.errors import SimulationError
from clutch_judder.model import driveline as dv
from clutch_judder.model import thermal, tyre
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.forcing import without_forcing
from clutch_judder.model.friction import FrictionCurve
from clutch_judder.model.friction_surface import FrictionSurface
from clutch_judder.settings import SimulationSettings, set_solver_names
from clutch_judder.solve import reference
from clutch_judder.solve.trajectory import SolverStats, Trajectory

RPM_PER_RAD_S = 30.0 / math.pi

# The columns of an engagement's time histories, in order (units in the names).
COLUMNS = (
    "time_s", "pedal_travel", "throttle", "plate_lift_mm", "clamp_load_n",
    "engine_speed_rpm", "disc_speed_rpm", "gearbox_speed_rpm", "wheel_speed_rpm",
    "vehicle_speed_m_s", "vehicle_accel_m_s2", "slip_speed_m_s", "friction_torque_nm",
    "engine_torque_nm", "damper_torque_nm", "stuck", "interface_temperature_c",
    "flywheel_face_temperature_c", "plate_face_temperature_c",
)


@dataclass
class Engagement:
    """The result of one take-up simulation.

    Attributes:
        signals: the ``COLUMNS`` at the output rate, by name (numpy arrays; ``stuck`` int8):
            what the scores read.
        takeup_start_s: first instant of transmitted torque (NaN if never).
        final_lock_s: instant of the last lock switch that no break followed, as located
            by the solver (NaN if the run ends slipping). Not the score's lock-up time
            (``scores``: first stuck stretch held >= 50 ms on the output grid).
        switches: (time [s], "lock" | "break" | "reverse") of every stick-slip switch.
        solver_stats: counts of the integration.
        energy_j: engine work and where it went [J] (see ``energy_balance``).
        wall_time_s: wall-clock time of the integration [s] (not deterministic).
        final_temperatures_c: the thermal nodes at the end [degC]
            (``thermal.NODE_NAMES`` order): where the next launch of a series starts.
        unforced_accel_m_s2: the vehicle acceleration [m/s^2] of the same take-up with the
            clamp-load forcing off (``forcing.without_forcing``: same driver, same initial
            state, same output grid), or None when the vehicle has no forcing. The forced
            part of the judder is the difference (``scoring.kind.forced_split``).
        model: the model the run integrated (``driveline.model_for``: the driveline,
            actuation chain, engine, thermal network, forcing and friction law), which the
            scores read (``scoring.record.score_take_up``) instead of building it again.

    ``timeseries`` is the same signals as a pandas DataFrame, built on first use: most runs
    of a campaign never keep their histories, and the frame costs ~1 ms to build.
    """

    signals: dict
    takeup_start_s: float
    final_lock_s: float
    switches: list
    solver_stats: SolverStats
    energy_j: dict
    wall_time_s: float
    final_temperatures_c: tuple = ()
    unforced_accel_m_s2: np.ndarray | None = None
    model: dv.Model | None = field(default=None, repr=False, compare=False)
    _frame: pd.DataFrame | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def timeseries(self) -> pd.DataFrame:
        """The ``COLUMNS`` at the output rate as a DataFrame (built once, on first use)."""
        if self._frame is None:
            self._frame = pd.DataFrame(self.signals, columns=list(COLUMNS))
        return self._frame


def initial_state(model: dv.Model, driver: DriverProfile,
                  initial_temperatures_c=None) -> np.ndarray:
    """Vehicle at rest, engine at idle, actuation chain in static equilibrium; the thermal
    nodes at ``initial_temperatures_c`` [degC] (None: all at ``thermal.initial_temperature``).
    Held by the hill-hold brake (``tyre.hold_mode``), the tyres start deflected to carry
    the grade (the vehicle stands on its braked wheels); unheld, undeflected."""
    y = np.zeros(dv.N_STATES)
    temps = thermal.initial_temperatures_c(model.thermal) if initial_temperatures_c is None \
        else tuple(float(v) for v in initial_temperatures_c)
    if len(temps) != thermal.N_NODES:
        raise ValueError(f"{thermal.N_NODES} node temperatures expected, got {len(temps)}")
    y[dv.TEMP:dv.TEMP + thermal.N_NODES] = temps
    w_idle, fuel = model.engine.idle_state()
    y[dv.W] = w_idle
    y[dv.UF] = fuel
    chain = model.chain
    y_b, x_p, x_c = chain.static_state(driver.pedal_travel(0.0) * chain.stroke_m)
    y[dv.YB], y[dv.XP], y[dv.XC] = y_b, x_p, x_c
    dl = model.driveline
    if tyre.hold_mode(dl.grip, driver) != tyre.HOLD_OFF:
        y[dv.TYRE] = tyre.deflection_for_rad(dl.grip, dl.shaft_k[3],
                                             dl.grade_n * dl.wheel_over_ratio_m)
    return y


def simulate(vehicle, curve: FrictionCurve | FrictionSurface, driver: DriverProfile,
             settings: SimulationSettings = SimulationSettings(),
             initial_temperatures_c=None) -> Engagement:
    """Simulate one take-up and return its time histories, switches, stats and energies.

    ``initial_temperatures_c``: the thermal nodes at the start [degC] (``thermal.NODE_NAMES``
    order; None: every node at the vehicle's ``thermal.initial_temperature``).
    """
    if driver.release_end_s > settings.duration_s:
        raise SimulationError(
            f"duration {settings.duration_s} s ends before the pedal release ({driver.release_end_s} s)")
    model = dv.model_for(vehicle, curve)  # built parts memoised per process
    try:
        y0 = initial_state(model, driver, initial_temperatures_c)
    except ValueError as exc:
        raise SimulationError(f"initial state: {exc}") from None
    t_out = output_times(settings.duration_s, settings.output_rate_hz)
    start = time.perf_counter()
    traj = _integrate(settings, model, driver, y0, t_out)
    wall = time.perf_counter() - start
    signals = signal_columns(traj, model, driver)
    return Engagement(
        signals=signals,
        takeup_start_s=_first(signals["time_s"], signals["clamp_load_n"] > 0.0),
        final_lock_s=_final_lockup(traj.switches), switches=traj.switches,
        solver_stats=traj.stats, energy_j=energy_balance(traj, model, y0), wall_time_s=wall,
        final_temperatures_c=tuple(float(v) for v in
                                   traj.final_y[dv.TEMP:dv.TEMP + thermal.N_NODES]),
        unforced_accel_m_s2=_unforced_accel(vehicle, curve, driver, settings, y0, t_out)
        if model.forcing.active else None, model=model)


def output_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """The output grid [s]: 0, 1/rate, ... up to ``duration_s``, the last sample never past
    it. ``arange`` can put the last point an ulp beyond the end (3.3 s at 500 Hz gives
    3.3000000000000003), where no solver integrates, and the fast solver then left that
    sample unwritten; it is moved back onto the end, every other point unchanged."""
    dt = 1.0 / rate_hz
    t_out = np.arange(0.0, duration_s + 0.5 * dt, dt)
    t_out[-1] = min(t_out[-1], duration_s)
    return t_out


def _unforced_accel(vehicle, curve, driver: DriverProfile, settings: SimulationSettings,
                    y0: np.ndarray, t_out: np.ndarray) -> np.ndarray:
    """The vehicle acceleration [m/s^2] of the take-up from ``y0`` with the forcing off:
    the counterfactual a forced run's judder is split against (``Engagement``). One more
    integration per forced run; the forcing does not enter the initial state."""
    model = dv.model_for(without_forcing(vehicle), curve)
    traj = _integrate(settings, model, driver, y0, t_out)
    accel = sampled_signals(traj, model, driver)["vehicle_accel_rad_s2"]
    return np.ascontiguousarray(accel * model.driveline.wheel_over_ratio_m)  # as signal_columns


def _integrate(settings: SimulationSettings, model: dv.Model, driver: DriverProfile,
               y0: np.ndarray, t_out: np.ndarray) -> Trajectory:
    """Run the solver that ``settings.solver`` names (``solver_named``)."""
    return solver_named(settings.solver).integrate(settings, model, driver, y0, t_out)


def prepare_solver(solver: str) -> float:
    """Make ``solver`` ready to run at full speed here and in the workers this process
    starts; return the time it took [s] (0 for the reference). An unknown name is an error.

    numba compiles the fast stepper on first use: 25-45 s on a machine with an empty cache,
    ~0.5 s to load the cache after that. A campaign calls this in the parent process before
    its runs start, so the compile is paid once and never counts against a run's wall-time
    limit (the workers then load the cache the parent wrote).
    """
    return solver_named(solver).prepare()


def _integrate_fast(settings: SimulationSettings, model: dv.Model, driver: DriverProfile,
                    y0: np.ndarray, t_out: np.ndarray) -> Trajectory:
    from clutch_judder.solve import fast
    return fast.integrate(model, driver, y0, settings.duration_s, t_out)


def _prepare_fast() -> float:
    """Integrate 10 ms of the packaged reference vehicle on a flat friction curve, which
    type-checks every compiled function a real run calls (numba compiles a function with its
    callees at once); the time it took [s]."""
    from clutch_judder.model.vehicle import load_vehicle
    from clutch_judder.solve import fast

    start = time.perf_counter()
    model = dv.build_model(load_vehicle("reference"), FrictionCurve((0.0, 1.0), (0.4, 0.4)))
    driver = DriverProfile()
    fast.integrate(model, driver, initial_state(model, driver), 0.01,
                   np.array([0.0, 0.005, 0.01]))
    return time.perf_counter() - start


def _integrate_reference(settings: SimulationSettings, model: dv.Model,
                         driver: DriverProfile, y0: np.ndarray,
                         t_out: np.ndarray) -> Trajectory:
    return reference.integrate(model, driver, y0, settings.duration_s, t_out, settings.rtol,
                               settings.atol)


def _nothing_to_prepare() -> float:
    return 0.0


@dataclass(frozen=True)
class Solver:
    """An integrator ``simulate`` can run: ``integrate(settings, model, driver, y0, t_out)``
    returns the ``Trajectory`` on the output grid ``t_out`` [s]; ``prepare()`` readies it in
    this process (a compile, say) and returns the time it took [s]."""

    integrate: Callable[..., Trajectory]
    prepare: Callable[[], float]


# The integrators by name (``SimulationSettings.solver``). ``settings.SOLVERS`` lists the
# same names for the loaders, which validate a campaign or an option without importing a
# solver; tests/unit/test_solver_registry.py keeps the two equal.
SOLVERS_BY_NAME: dict[str, Solver] = {
    "fast": Solver(_integrate_fast, _prepare_fast),
    "reference": Solver(_integrate_reference, _nothing_to_prepare),
}


def register_solver(name: str, solver: Solver) -> None:
    """Make ``solver`` runnable by ``name`` (``[simulation] solver``, ``--solver``).

    A registration lives in the process that made it: a campaign's process-pool or Dask
    workers see it only when it is made by a module they import (docs/architecture.md,
    "A solver"). An existing name is an error (``unregister_solver`` first).
    """
    if name in SOLVERS_BY_NAME:
        raise ValueError(f"a solver named {name!r} is already registered")
    SOLVERS_BY_NAME[name] = solver
    set_solver_names(tuple(SOLVERS_BY_NAME))


def unregister_solver(name: str) -> None:
    """Undo ``register_solver(name, ...)`` (a test's toy solver)."""
    del SOLVERS_BY_NAME[name]
    set_solver_names(tuple(SOLVERS_BY_NAME))


def solver_named(name: str) -> Solver:
    """The registered solver called ``name``; an unknown name is a ``ValueError`` that lists
    the known ones (it used to run the reference solver silently)."""
    try:
        return SOLVERS_BY_NAME[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown solver {name!r}; expected one of "
                         f"{', '.join(SOLVERS_BY_NAME)}") from None


def energy_balance(traj, model: dv.Model, y0: np.ndarray) -> dict:
    """Engine work and its destinations over the run [J], with the relative residual."""
    yf = traj.final_y
    d_mech = traj.final_energy_j - dv.mechanical_energy(y0, model.driveline, dv.SLIP, 0.0)
    out = {
        "engine_work_j": yf[dv.E_ENG], "mechanical_energy_change_j": d_mech,
        "clutch_friction_j": yf[dv.E_FRIC], "viscous_loss_j": yf[dv.E_VISC],
        "damper_hysteresis_j": yf[dv.E_HYST], "road_load_j": yf[dv.E_ROAD],
        "tyre_slip_loss_j": yf[dv.E_TYRE], "brake_loss_j": yf[dv.E_BRAKE],
    }
    sinks = d_mech + yf[dv.E_FRIC] + yf[dv.E_VISC] + yf[dv.E_HYST] + yf[dv.E_ROAD] \
        + yf[dv.E_TYRE] + yf[dv.E_BRAKE]
    out["residual_j"] = yf[dv.E_ENG] - sinks
    out["relative_residual"] = out["residual_j"] / max(abs(yf[dv.E_ENG]), 1e-12)
    out.update(heat_balance(yf, model, y0))
    return {k: float(v) for k, v in out.items()}


def heat_balance(yf: np.ndarray, model: dv.Model, y0: np.ndarray) -> dict:
    """Where the clutch friction loss went [J]: heat stored in the thermal nodes plus heat
    lost to ambient, with the residual (friction loss - both) and its relative size."""
    nodes = slice(dv.TEMP, dv.TEMP + thermal.N_NODES)
    stored = thermal.stored_heat_j(model.thermal, yf[nodes], y0[nodes])
    residual = yf[dv.E_FRIC] - stored - yf[dv.E_AMB]
    return {"heat_stored_j": stored, "heat_to_ambient_j": yf[dv.E_AMB],
            "heat_residual_j": residual,
            "heat_relative_residual": residual / max(abs(yf[dv.E_FRIC]), 1e-12)}


def sampled_signals(traj: Trajectory, model: dv.Model, driver: DriverProfile) -> dict:
    """The ``driveline.Signals`` at every sample, by name (arrays of the samples).

    Taken from the trajectory when its solver computed them, else re-evaluated per sample
    with the Python model.
    """
    if traj.signals is not None:
        return traj.signals
    sig = np.empty((len(traj.t), len(dv.SIGNAL_NAMES)))
    for k in range(len(traj.t)):
        y = traj.y[k]
        offset = y[dv.TH + 1] - y[dv.TH]
        sig[k] = dv.evaluate(traj.t[k], y, model, driver, int(traj.mode[k]), offset,
                             float(traj.direction[k]))[1]
    return dict(zip(dv.SIGNAL_NAMES, sig.T))


def signal_columns(traj: Trajectory, model: dv.Model, driver: DriverProfile) -> dict:
    """The ``COLUMNS`` from the sampled states and signals, by name (``COLUMNS`` order)."""
    dl = model.driveline
    sig = sampled_signals(traj, model, driver)
    w = traj.y[:, dv.W:dv.W + 7]
    r_over_i = dl.wheel_over_ratio_m
    data = {
        "time_s": traj.t,
        "pedal_travel": sig["pedal_travel"] if "pedal_travel" in sig
        else np.array([driver.pedal_travel(t) for t in traj.t]),
        "throttle": sig["throttle"] if "throttle" in sig
        else np.array([driver.throttle_at(t) for t in traj.t]),
        "plate_lift_mm": traj.y[:, dv.XP] * 1e3,
        "clamp_load_n": sig["clamp_load_n"],
        "engine_speed_rpm": w[:, 0] * RPM_PER_RAD_S,
        "disc_speed_rpm": w[:, 1] * RPM_PER_RAD_S,
        "gearbox_speed_rpm": w[:, 2] * RPM_PER_RAD_S,
        "wheel_speed_rpm": w[:, 5] * RPM_PER_RAD_S / dl.overall_ratio,
        "vehicle_speed_m_s": w[:, 6] * r_over_i,
        "vehicle_accel_m_s2": sig["vehicle_accel_rad_s2"] * r_over_i,
        "slip_speed_m_s": dl.radius_m * (w[:, 0] - w[:, 1]),
        "friction_torque_nm": sig["clutch_torque_nm"],
        "engine_torque_nm": sig["engine_torque_nm"],
        "damper_torque_nm": sig["damper_torque_nm"],
        "stuck": traj.mode.astype(np.int8),
        "interface_temperature_c": np.maximum(traj.y[:, dv.FACE_FW], traj.y[:, dv.FACE_PP]),
        "flywheel_face_temperature_c": traj.y[:, dv.FACE_FW],
        "plate_face_temperature_c": traj.y[:, dv.FACE_PP],
    }
    # contiguous, as a DataFrame's column is (the scores' sums see the same memory layout)
    return {name: np.ascontiguousarray(data[name]) for name in COLUMNS}


def _first(t: np.ndarray, mask) -> float:
    """The first ``t`` [s] where ``mask`` holds (NaN if nowhere)."""
    idx = np.flatnonzero(np.asarray(mask))
    return float(t[idx[0]]) if idx.size else float("nan")


def _final_lockup(switches) -> float:
    """Time of the last lock that no break followed (NaN if the run ends slipping)."""
    if switches and switches[-1][1] == "lock":
        return float(switches[-1][0])
    return float("nan")
