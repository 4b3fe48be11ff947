"""The measured-log layer against known truth: units, resampling, the window from speeds,
the replay driver from traces, the calibrated vehicle file (no simulation here)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clutch_judder.errors import InputError
from clutch_judder.logs import calibrate as cal
from clutch_judder.logs.reading import (ChannelNames, RawChannel, csv_channels, read_log,
                                        unit_factor)
from clutch_judder.logs.replay import pedal_table, throttle_trace
from clutch_judder.logs.window import measured_window
from clutch_judder.model.vehicle import load_vehicle, load_vehicle_text, read_vehicle_text


@pytest.mark.parametrize("unit, kind, factor", [
    ("g", "accel", 9.80665), ("m/s²", "accel", 1.0), ("m/s^2", "accel", 1.0),
    ("rad/s", "speed", 30.0 / math.pi), ("1/min", "speed", 1.0), ("U/min", "speed", 1.0),
    ("%", "travel", 0.01), ("-", "travel", 1.0), ("mm", "travel", 1.0 / 143.6),
])
def test_units_convert_to_the_models(unit, kind, factor):
    assert unit_factor(unit, kind, "log", "ch", 143.6) == pytest.approx(factor)


@pytest.mark.parametrize("unit, kind", [("km/h", "accel"), ("", "speed"), ("bar", "travel"),
                                        ("mm", "speed")])
def test_an_unknown_unit_is_refused_naming_the_channel(unit, kind):
    with pytest.raises(InputError, match=r"log: channel 'ch': unit '.*' is not"):
        unit_factor(unit, kind, "log", "ch", 143.6)


def test_a_csv_log_keeps_each_channels_own_samples_and_reads_decimal_commas(tmp_path):
    text = ("# logger export\ntime [ms];Acc [g];Eng [rpm]\n0;0,1;800\n5;0,2;\n10;0,3;810\n"
            "15;0,4;\n")
    channels = {c.name: c for c in csv_channels(text, tmp_path / "x.csv")}
    assert list(channels) == ["Acc", "Eng"]
    np.testing.assert_allclose(channels["Acc"].time_s, [0.0, 0.005, 0.01, 0.015])
    np.testing.assert_allclose(channels["Eng"].time_s, [0.0, 0.01])
    np.testing.assert_allclose(channels["Acc"].samples, [0.1, 0.2, 0.3, 0.4])
    assert channels["Acc"].unit == "g"


def test_a_csv_log_with_quoted_header_cells_keeps_their_units(tmp_path):
    """Loggers quote their header cells ("AccX [g]"): the cells are CSV, not split text
    (the log reader reads them with rigcsv.header_and_rows, the rig reader's own)."""
    text = '"time [s]";"AccX [g]";"Eng; speed [rpm]"\n0;0,1;800\n0,01;0,2;810\n'
    channels = {c.name: c for c in csv_channels(text, tmp_path / "x.csv")}
    assert list(channels) == ["AccX", "Eng; speed"]
    assert channels["AccX"].unit == "g" and channels["Eng; speed"].unit == "rpm"
    np.testing.assert_allclose(channels["AccX"].samples, [0.1, 0.2])


def test_channels_at_different_rates_meet_on_the_accelerations_time_base(tmp_path):
    """A 200 Hz ramp and a 100 Hz ramp (speeds linear in time: interpolation is exact)."""
    t_fast = np.arange(0.0, 1.0, 0.005)
    t_slow = np.arange(0.002, 1.0, 0.01)
    rows = ["time [s],a [m/s^2],e [rpm],g [rad/s]"]
    stamps = sorted(set(np.round(t_fast, 6)) | set(np.round(t_slow, 6)))
    fast, slow = set(np.round(t_fast, 6)), set(np.round(t_slow, 6))
    for t in stamps:
        rows.append(",".join([f"{t:.6f}", f"{2 * t:.6f}" if t in fast else "",
                              f"{800 + 100 * t:.6f}" if t in slow else "",
                              f"{10 * t:.6f}" if t in slow else ""]))
    path = tmp_path / "l.csv"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    log = read_log(path, ChannelNames("a", "e", "g"))
    t = log.signals["time_s"]
    assert np.median(np.diff(t)) == pytest.approx(0.005)
    assert t[0] == pytest.approx(0.005)   # the first 200 Hz sample once every channel began
    np.testing.assert_allclose(log.signals["engine_speed_rpm"], 800 + 100 * t, atol=1e-6)
    np.testing.assert_allclose(log.signals["gearbox_speed_rpm"], 10 * t * 30 / math.pi,
                               atol=1e-6)
    assert [u.line().split(" <- ")[0] for u in log.used] == [
        "vehicle_accel_m_s2", "engine_speed_rpm", "gearbox_speed_rpm"]


def test_a_file_that_is_not_mdf_is_one_input_error(tmp_path):
    path = tmp_path / "x.mf4"
    path.write_bytes(b"not an mdf file" * 10)
    with pytest.raises(InputError, match="not a readable MDF file"):
        read_log(path)


def _launch(contact_s=0.5, lock_s=0.9, rate_hz=500.0, swing_rpm=150.0):
    """Speeds of an idealised launch: the gearbox rises linearly from contact to lock-up,
    then follows the engine with a 7 Hz damper swing of ``swing_rpm``."""
    t = np.arange(0.0, 1.5, 1.0 / rate_hz)
    engine = np.full(t.size, 900.0)
    gearbox = np.clip((t - contact_s) / (lock_s - contact_s), 0.0, 1.0) * 900.0
    after = t > lock_s
    gearbox[after] += swing_rpm * np.sin(2 * math.pi * 7.0 * (t[after] - lock_s))
    return t, engine, gearbox


def test_the_window_starts_at_the_rise_and_ends_at_lock_up_despite_the_damper_swing():
    t, engine, gearbox = _launch()
    start, end, locked = measured_window(t, engine, gearbox, "log")
    assert locked and start == pytest.approx(0.5, abs=0.004)
    assert end == pytest.approx(0.9, abs=0.004)


def test_a_record_that_never_locks_is_scored_to_its_end():
    t, engine, gearbox = _launch(lock_s=3.0)
    start, end, locked = measured_window(t, engine, gearbox, "log")
    assert not locked and end == t[-1]


@pytest.mark.parametrize("gearbox", ["still", "moving"])
def test_no_take_up_in_the_record_is_an_input_error(gearbox):
    t, engine, _ = _launch()
    speed = np.zeros(t.size) if gearbox == "still" else np.full(t.size, 400.0)
    with pytest.raises(InputError, match="no take-up in the record"):
        measured_window(t, engine, speed, "log")


def test_the_pedal_table_has_the_traces_corners_not_its_noise():
    t = np.arange(0.0, 2.0, 0.02)
    truth = np.interp(t, [0.0, 0.3, 1.3, 2.0], [1.0, 1.0, 0.0, 0.0])
    noisy = truth + np.random.default_rng(1).normal(0.0, 0.001, t.size)
    knots, travel = pedal_table(t, noisy)
    assert len(knots) <= 6
    np.testing.assert_allclose(np.interp(t, knots, travel), truth, atol=0.01)


def test_a_throttle_ramp_is_recovered_from_its_trace():
    t = np.arange(0.0, 2.0, 0.02)
    trace = 0.25 * np.clip((t - 0.4) / 0.5, 0.0, 1.0)
    throttle = throttle_trace(t, trace)
    assert throttle.level == pytest.approx(0.25)
    np.testing.assert_allclose(np.interp(t, throttle.time_s, throttle.value), trace, atol=0.01)
    assert throttle_trace(t, np.zeros(t.size)).time_s == ()


def test_the_calibrated_file_changes_only_the_fitted_entries_and_loads():
    text = read_vehicle_text("reference")
    fit = cal.Calibration(
        values={p.key: v for p, v in zip(cal.PARAMETERS, (1.9, 0.05, 5000.0))},
        prior={p.key: v for p, v in zip(cal.PARAMETERS, (1.3747, 0.04, 5000.0))},
        prior_replays=(), replays=(), measured=(), iterations=1, converged=True)

    class Log:
        class path:
            name = 'run "1".mf4'
        sha256 = "ab" * 32

    notes = {p.key: cal.prior_note(text, "reference", p.key) for p in cal.PARAMETERS}
    new = cal.calibrated_text(text, "reference", fit, [Log], notes)
    changed = [(a, b) for a, b in zip(text.splitlines(), new.splitlines()) if a != b]
    assert len(changed) == 2 and len(new.splitlines()) == len(text.splitlines())
    vehicle = load_vehicle_text(new, "reference")
    assert vehicle.parameters.calibration.post_gearbox_stiffness_factor == pytest.approx(1.9)
    assert vehicle.parameters.damping.modal_damping_ratio == pytest.approx(0.05)
    assert 'run \\"1\\".mf4' in new and "ab" * 32 in vehicle.sources[
        "damping.modal_damping_ratio"]
    assert load_vehicle().parameters.actuation.clamp_load_nominal == \
        vehicle.parameters.actuation.clamp_load_nominal


def test_a_throttle_blip_is_kept_in_the_table_not_fitted_away():
    """A blip (0.6 for 0.2 s before a held 0.2, with 0.2 % sensor noise) is no ramp to a held
    level: the table keeps it (peak, the held level after it) with few knots, so the replayed
    engine is driven by the blip (``test_cli_log`` replays one)."""
    t = np.arange(0.0, 2.0, 0.005)
    blip = np.interp(t, [0.0, 0.3, 0.32, 0.48, 0.5, 2.0], [0.0, 0.0, 0.6, 0.6, 0.2, 0.2])
    noisy = blip + np.random.default_rng(3).normal(0.0, 0.002, t.size)
    throttle = throttle_trace(t, noisy)
    assert len(throttle.time_s) <= 20 and throttle.level == pytest.approx(0.2, abs=0.005)
    replayed = np.interp(t, throttle.time_s, throttle.value)
    assert replayed[(t > 0.35) & (t < 0.45)].min() > 0.55
    assert np.abs(replayed - blip)[(t < 0.25) | (t > 0.6)].max() < 0.01
    assert throttle.rms_misfit < 0.05
