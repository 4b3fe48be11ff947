"""A small synthetic campaign archive for tests of readers and the report.

The numbers are plausible, not simulated: a take-up ramp with a 7 Hz oscillation of the
vehicle acceleration that grows during slip and decays after lock-up. Two layouts
(docs/architecture.md "Archive"): schema 2 (``layout=2``: results.parquet, materials.parquet,
``timeseries/<run_id>.parquet`` per kept run, float32 signals, as ``ArchiveWriter`` writes
them) and the old schema 1 (``layout=1``: one consolidated float64 timeseries.parquet), each
file carrying the ``clutch_judder`` provenance JSON in its Parquet key-value metadata.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

PROVENANCE_KEY = b"clutch_judder"

from clutch_judder.archive.files import atomic_write_parquet, timeseries_file
from clutch_judder.archive.provenance import run_provenance
from clutch_judder.archive.schema import (TIMESERIES_DIR, result_fields, timeseries_fields,
                                          timeseries_table)

RESULT_COLUMNS = list(result_fields())
TIMESERIES_COLUMNS = list(timeseries_fields())

CAMPAIGN_NAME = "synthetic"
JUDDER_FREQUENCY_HZ = 7.0
DURATION_S = 6.0
SAMPLE_RATE_HZ = 200.0
TAKEUP_START_S = 1.0
LOCKUP_TIME_S = 4.0
FAILURE_REASON = "SimulationError: step size underflow at t = 2.3 s"

_DRIVERS = [("normal", "linear", 5.0), ("half-speed", "linear", 10.0)]


def _material_ids(n_runs: int) -> list[str]:
    return [f"syn-m{i:02d}" for i in range(max(1, (n_runs + 1) // 2))]


def _run_table(n_runs: int) -> list[tuple[str, str, str, float]]:
    """(run_id, material, driver, pedal_release_s) for ``n_runs`` runs."""
    materials = _material_ids(n_runs)
    runs = []
    for i in range(n_runs):
        material = materials[i // len(_DRIVERS) % len(materials)]
        driver, _, release_s = _DRIVERS[i % len(_DRIVERS)]
        runs.append((f"{material}__{driver}__base", material, driver, release_s))
    return runs


def _material_index(material: str) -> int:
    return int(material.removeprefix("syn-m"))


def _gradient_s_m(index: int) -> float:
    """Friction gradient dmu/dv [s/m] of the ``index``-th synthetic material."""
    return -0.002 - 0.002 * index


def _timeseries(run_id: str, index: int) -> pd.DataFrame:
    """One plausible take-up: engine speed falls, disc speed rises to meet it at lock-up."""
    t = np.arange(0.0, DURATION_S, 1.0 / SAMPLE_RATE_HZ)
    ramp = np.clip((t - TAKEUP_START_S) / (LOCKUP_TIME_S - TAKEUP_START_S), 0.0, 1.0)
    amp = 0.1 * (1 + index) * np.where(
        t < LOCKUP_TIME_S,
        np.exp(0.3 * (t - LOCKUP_TIME_S)) * (t >= TAKEUP_START_S),
        np.exp(-2.0 * (t - LOCKUP_TIME_S)),
    )
    wiggle = np.sin(2 * np.pi * JUDDER_FREQUENCY_HZ * (t - TAKEUP_START_S))
    engine_rpm = 1000.0 - 200.0 * ramp
    disc_rpm = 800.0 * ramp + 5.0 * amp * wiggle
    stuck = (t >= LOCKUP_TIME_S).astype(np.int8)
    slip_m_s = (engine_rpm - disc_rpm) * 2 * np.pi / 60 * 0.1
    accel = 1.2 * ramp * (1 - stuck) + 0.3 * stuck + amp * wiggle
    speed = np.cumsum(accel) / SAMPLE_RATE_HZ
    clamp = 4000.0 * ramp + 50.0 * amp * wiggle
    return pd.DataFrame({
        "run_id": run_id, "time_s": t,
        "pedal_travel": 1.0 - np.clip(t / 5.0, 0.0, 1.0), "throttle": 0.0,
        "plate_lift_mm": 2.0 * (1 - ramp), "clamp_load_n": clamp,
        "engine_speed_rpm": engine_rpm, "disc_speed_rpm": disc_rpm,
        "gearbox_speed_rpm": disc_rpm, "wheel_speed_rpm": disc_rpm / 15.0,
        "vehicle_speed_m_s": speed, "vehicle_accel_m_s2": accel,
        "slip_speed_m_s": slip_m_s, "friction_torque_nm": 0.35 * clamp * 0.1,
        "engine_torque_nm": 40.0 * (1 - ramp), "damper_torque_nm": 0.3 * clamp * 0.1,
        "stuck": stuck, "interface_temperature_c": 20.0 + np.cumsum(np.abs(slip_m_s)) * 1e-3,
        "flywheel_face_temperature_c": 20.0 + np.cumsum(np.abs(slip_m_s)) * 0.9e-3,
        "plate_face_temperature_c": 20.0 + np.cumsum(np.abs(slip_m_s)) * 1e-3,
    })[TIMESERIES_COLUMNS]


def _result_row(run: tuple[str, str, str, float], index: int, name: str, failed: bool,
                failure_reason: str) -> dict:
    run_id, material, driver, release_s = run
    nan = float("nan")
    row = {c: "" if c in _STRING_COLUMNS else nan for c in RESULT_COLUMNS}
    row.update(
        run_id=run_id, series_id=run_id, launch=1, campaign=CAMPAIGN_NAME, material=material,
        material_name=f"{name} {material}", material_revision="1",
        material_sha256=hashlib.sha256(material.encode()).hexdigest(), driver=driver,
        driver_shape="linear", variant="base", pedal_release_s=release_s, throttle=0.0,
        dmu_dv_s_m=_gradient_s_m(_material_index(material)), n_steps=0, n_rhs=0, n_events=0, wall_time_s=0.01,
    )
    if failed:
        row.update(status="failed", error=failure_reason, verdict="")
        return row
    amplitude = 0.1 * (1 + index)
    row.update(
        status="ok", error="", slip_speed_max_m_s=2.0, dominant_frequency_hz=JUDDER_FREQUENCY_HZ,
        amplitude_m_s2=amplitude, gearbox_frequency_hz=JUDDER_FREQUENCY_HZ,
        gearbox_amplitude_rpm=5.0 * amplitude, growth_rate_1_s=0.3, transient_amplitude_m_s2=amplitude,
        takeup_start_s=TAKEUP_START_S, lockup_time_s=LOCKUP_TIME_S, peak_clamp_load_n=4000.0,
        min_clamp_load_n=0.0, slip_energy_j=5000.0, linear_frequency_hz=JUDDER_FREQUENCY_HZ,
        damping_ratio=0.02 - 0.01 * index, critical_dmu_dv_s_m=-0.004,
        critical_margin_s_m=_gradient_s_m(_material_index(material)) + 0.004,
        interface_temperature_max_c=25.0 + index,
        verdict="pass" if amplitude <= 0.3 else "fail",
        judder_kind="self-excited" if 0.02 - 0.01 * index < 0.0 else "none",
        n_steps=1000 + index, n_rhs=3000 + index, n_events=2,
        mean_slope_damping_ratio=0.03, self_excited_s=0.0 if index < 2 else 0.1 * index,
        stability_explanation=f"least stable at {1 + index} m/s <of run {index}>",
    )
    return row


def _materials(material_ids: list[str]) -> pd.DataFrame:
    speed = np.array([0.0, 5.0, 10.0, 20.0, 30.0])
    frames = [pd.DataFrame({"material": m, "slip_speed_m_s": speed,
                            "mu": 0.43 + _gradient_s_m(i) * speed})
              for i, m in enumerate(material_ids)]
    return pd.concat(frames, ignore_index=True)


def synthetic_provenance(material_ids: list[str], layout: int = 1) -> dict:
    """The provenance JSON written into every Parquet file of the synthetic archive."""
    campaign_toml = (
        f'[campaign]\nname = "{CAMPAIGN_NAME}"\ndescription = "test <b>campaign</b> & co"\n\n'
        '[scoring]\nband_hz = [5.0, 20.0]\n'
    )
    return {
        "tool_version": "0.1.0", "git_revision": "0123456789abcdef",
        "campaign": CAMPAIGN_NAME,
        "campaign_sha256": hashlib.sha256(campaign_toml.encode()).hexdigest(),
        "campaign_toml": campaign_toml, "vehicle_sha256": "ab" * 32,
        "material_sha256": {m: hashlib.sha256(m.encode()).hexdigest() for m in material_ids},
        "created_utc": "2024-01-01T00:00:00Z", "schema_version": layout,
        **({"archive": {"timeseries": "all", "worst_n": 20}} if layout >= 2 else {}),
    }


_INTEGER_COLUMNS = {"n_steps": pa.int64(), "n_rhs": pa.int64(), "n_events": pa.int64(),
                    "stuck": pa.int8(), "launch": pa.int64()}
# Every string column of the results registry (new ones are picked up), and of the others.
_STRING_COLUMNS = {c for c, (typ, _, _) in result_fields().items() if typ == pa.string()} \
    | {"run_id", "material"}


def _arrow_type(column: str) -> pa.DataType:
    """The on-disk type of a column (docs/architecture.md: strings, float64, int64, int8)."""
    if column in _STRING_COLUMNS:
        return pa.string()
    return _INTEGER_COLUMNS.get(column, pa.float64())


def _write_parquet(frame: pd.DataFrame, path: Path, provenance: dict) -> None:
    schema = pa.schema([pa.field(c, _arrow_type(c)) for c in frame.columns])
    table = pa.Table.from_pandas(frame, schema=schema, preserve_index=False)
    metadata = dict(table.schema.metadata or {})
    metadata[PROVENANCE_KEY] = json.dumps(provenance, sort_keys=True).encode()
    pq.write_table(table.replace_schema_metadata(metadata), path)


def write_synthetic_archive(directory: str | Path, n_runs: int = 3, with_failure: bool = True,
                            material_name: str = "Synthetic lining",
                            failure_reason: str = FAILURE_REASON, layout: int = 2) -> Path:
    """Write an archive of ``n_runs`` runs into ``directory``; the last fails if ``with_failure``.

    ``material_name`` is the prefix of every material's display name and ``failure_reason``
    the error of the failed run (use them to test escaping of user text). ``layout`` is the
    archive schema version (2 current, 1 the old consolidated layout). Returns the directory.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    runs = _run_table(n_runs)
    failed = [with_failure and i == n_runs - 1 for i in range(n_runs)]
    results = pd.DataFrame([_result_row(run, i, material_name, failed[i], failure_reason)
                            for i, run in enumerate(runs)], columns=RESULT_COLUMNS)
    series = [_timeseries(run[0], i) for i, run in enumerate(runs) if not failed[i]]
    timeseries = (pd.concat(series, ignore_index=True) if series
                  else pd.DataFrame({c: pd.Series(dtype=object if c == "run_id" else float)
                                   for c in TIMESERIES_COLUMNS}))
    material_ids = sorted(set(results["material"]))
    provenance = synthetic_provenance(material_ids, layout)
    _write_parquet(results, directory / "results.parquet", provenance)
    _write_parquet(_materials(material_ids), directory / "materials.parquet", provenance)
    if layout == 1:
        _write_parquet(timeseries, directory / "timeseries.parquet", provenance)
        return directory
    (directory / TIMESERIES_DIR).mkdir(exist_ok=True)
    for frame in series:
        run_id = frame["run_id"].iloc[0]
        atomic_write_parquet(
            timeseries_table(run_id, frame.drop(columns="run_id")),
            timeseries_file(directory, run_id),
            run_provenance(provenance, str(run_id).split("__")[0]))
    return directory
