"""Fast against reference solver on issue 8's agreement set, and the cost of a run's stages.

The agreement set: every run of ``campaigns/centea-1999.toml`` and ``campaigns/reference.toml``
plus the sign-off campaign's hasty, slow and dwell drivers (nominal clamp load) for a
negative (``maucher-n0075``), a flat and a positive (``paper-mu043-p008``) lining. Each run
is simulated and scored by ``pipeline.execute_run`` with each solver; the deviations are
amplitude [%], dominant frequency [Hz], lock-up time [ms], growth rate [%], verdict, and the
fast path's energy residual.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from clutch_judder.archive.provenance import provenance
from clutch_judder.archive.writer import ArchiveWriter
from clutch_judder.campaign.expand import load_campaign
from clutch_judder.campaign.spec import RunSpec
from clutch_judder.model import driveline as dv
from clutch_judder.model.driveline import build_driveline
from clutch_judder.model.linear import assess_judder
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.run.pipeline import base_fields, execute_run, score_engagement
from clutch_judder.scoring.fit import score_signals
from clutch_judder.scoring.window import takeup_window
from clutch_judder.settings import ArchiveSettings
from clutch_judder.simulation.engagement import initial_state, signal_columns, simulate
from clutch_judder.solve import fast

REPO = Path(__file__).resolve().parents[1]
SIGNOFF_DRIVERS = ("hasty", "slow", "dwell")
SIGNOFF_LININGS = ("maucher-n0075", "paper-mu043-flat", "paper-mu043-p008")
SIGNOFF_VARIANT = "clamp-100"


@dataclass
class Deviation:
    """Fast minus reference on one run."""

    run_id: str
    amplitude_pct: float
    frequency_hz: float
    lockup_ms: float
    growth_pct: float
    same_verdict: bool
    fast_residual: float
    reference_s: float
    fast_s: float


def agreement_specs() -> list[RunSpec]:
    """The runs of the agreement set (see the module doc)."""
    specs = []
    for name in ("centea-1999", "reference"):
        specs += load_campaign(REPO / "campaigns" / f"{name}.toml").runs
    signoff = load_campaign(REPO / "campaigns" / "signoff.toml").runs
    specs += [s for s in signoff if s.driver.name in SIGNOFF_DRIVERS
              and s.variant == SIGNOFF_VARIANT and s.material.id in SIGNOFF_LININGS]
    return specs


def _with_solver(spec: RunSpec, solver: str) -> RunSpec:
    return replace(spec, simulation=replace(spec.simulation, solver=solver))


def _diff_pct(new: float, old: float) -> float:
    return abs(new - old) / max(abs(old), 1e-300) * 100.0


def _both_nan_or(a: float, b: float, value: float) -> float:
    return 0.0 if (math.isnan(a) and math.isnan(b)) else value


def compare_run(spec: RunSpec) -> Deviation:
    """Run one spec with both solvers; raise if either fails."""
    records, walls = {}, {}
    for solver in ("reference", "fast"):
        start = time.perf_counter()
        records[solver], _ = execute_run(_with_solver(spec, solver))
        walls[solver] = time.perf_counter() - start
        if records[solver]["status"] != "ok":
            raise SystemExit(f"{spec.run_id} ({solver}): {records[solver]['error']}")
    r, f = records["reference"], records["fast"]
    lock_r, lock_f = r["lockup_time_s"], f["lockup_time_s"]
    eng = simulate(load_vehicle(spec.vehicle_source, dict(spec.vehicle_overrides)),
                   spec.material.curve(), spec.driver, _with_solver(spec, "fast").simulation)
    return Deviation(
        spec.run_id, _diff_pct(f["amplitude_m_s2"], r["amplitude_m_s2"]),
        abs(f["dominant_frequency_hz"] - r["dominant_frequency_hz"]),
        _both_nan_or(lock_r, lock_f, abs(lock_f - lock_r) * 1e3),
        _diff_pct(f["growth_rate_1_s"], r["growth_rate_1_s"]), f["verdict"] == r["verdict"],
        eng.energy_j["relative_residual"], walls["reference"], walls["fast"])


def stage_costs(spec: RunSpec, repeats: int = 5) -> dict[str, float]:
    """Best wall time [s] of each stage of one run with the fast solver (cache warm)."""
    spec = _with_solver(spec, "fast")
    vehicle = load_vehicle(spec.vehicle_source, dict(spec.vehicle_overrides))
    curve = spec.material.curve()
    model = dv.build_model(vehicle, curve)
    y0 = initial_state(model, spec.driver)
    t_out = np.arange(0.0, spec.simulation.duration_s + 0.0005, 1.0 / spec.simulation.output_rate_hz)
    eng = simulate(vehicle, curve, spec.driver, spec.simulation)
    ts = eng.timeseries
    t = ts["time_s"].to_numpy()
    window = takeup_window(t, ts["friction_torque_nm"].to_numpy(), ts["stuck"].to_numpy())
    record = {**base_fields(spec), **score_engagement(eng, spec),
              "status": "ok", "error": "", "wall_time_s": 0.0}
    traj = fast.integrate(model, spec.driver, y0, spec.simulation.duration_s, t_out)
    with tempfile.TemporaryDirectory(prefix="bench-stage-") as tmp:
        stages = {
            "load vehicle + build model": lambda: dv.build_model(
                load_vehicle(spec.vehicle_source, dict(spec.vehicle_overrides)), curve),
            "simulate (integrate)": lambda: fast.integrate(model, spec.driver, y0,
                                                           spec.simulation.duration_s, t_out),
            "signals (time histories)": lambda: signal_columns(traj, model, spec.driver),
            "scoring fits": lambda: score_signals(
                t, ts["vehicle_accel_m_s2"].to_numpy(), ts["gearbox_speed_rpm"].to_numpy(),
                window, spec.scoring.band_hz),
            "linear analysis": lambda: assess_judder(build_driveline(vehicle.parameters), -0.008,
                                                     4000.0, 100.0),
        }
        add = _running_archive(Path(tmp), record, 2 * repeats)
        stages["archive add, histories kept"] = lambda: add(ts)
        stages["archive add, scores only"] = lambda: add(None)
        return {name: _best(fn, repeats) for name, fn in stages.items()}


def _running_archive(root: Path, record: dict, n_adds: int):
    """``add(ts)``: archive one more run (``record`` under a new id) into an archive that
    already holds one, as a campaign adds after its first run (every run keeps its
    histories when given them; results.parquet rewritten at most every 2 s)."""
    ids = [f"{record['run_id']}-{i:03d}" for i in range(n_adds + 1)]
    writer = ArchiveWriter(root / "running", ids, provenance(campaign="bench"),
                           ArchiveSettings("all"))
    writer.add({**record, "run_id": ids[0]})
    fresh = iter(ids[1:])
    return lambda ts: writer.add({**record, "run_id": next(fresh)}, ts)


def _best(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best
