"""``clutch-judder log``: measured launches, written as a logger would from simulated runs.

The logs (tests/synthetic_logs.py) are MDF4 and MDF3 files written by asammdf and a CSV
export with ';' and a decimal comma: the acceleration in g at 200 Hz, the engine speed in
rpm and the gearbox speed in rad/s at 100 Hz, the pedals in % at 50 Hz, each channel with
its own clock offset and Gaussian sensor noise (0.003 g, 2 rpm, 0.2 rad/s, 0.1 %).

Tolerances of a log's score against its run's (the run scored at 1 kHz, noise-free, the log
at 200 Hz with noise; measured worst cases over flat, negative and positive gradients in
brackets, over four gradients and both formats): take-up start and lock-up within 10 ms, one
sample of the 100 Hz speed channels the window is found from [4 ms, 2 ms]; dominant and
gearbox frequency within 0.1 Hz [0.045 Hz]; envelope-mean and peak amplitude within 8 %
[4 %]; growth rate within 0.6 1/s [0.35 1/s, on a 0.34 s window, where the noise's share of
the envelope slope is largest]; the judder kind equal.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

from clutch_judder.archive.schema import result_schema
from clutch_judder.cli.main import app
from clutch_judder.logs.scoring import ABSENT
from clutch_judder.materials.database import load_material_file
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.parameters import parameter
from clutch_judder.model.vehicle import load_vehicle
from clutch_judder.scoring.record import score_take_up
from clutch_judder.settings import SimulationSettings
from clutch_judder.simulation.engagement import simulate
from tests.paths import MATERIALS
from tests.synthetic_logs import CHANNEL_OPTIONS, write_csv, write_mdf

pytestmark = pytest.mark.slow
SCORE_CHANNELS = CHANNEL_OPTIONS[:6]
DRIVER = DriverProfile(name="log", shape="linear", pedal_release_s=1.0, throttle=0.18,
                       throttle_ramp_s=0.3)
SETTINGS = SimulationSettings(duration_s=1.6, output_rate_hz=1000.0)
TIME_TOL_S = 0.010
FREQ_TOL_HZ = 0.1
AMPLITUDE_REL_TOL = 0.08
GROWTH_TOL_1_S = 0.6


# The logged launches run on a high-grip road: since the tyres' grip (issue 19) the 1 s
# take-up spins the wheels on the reference's dry asphalt and locks before a judder window,
# and what is under test here is the log path, not the grip. Replays and calibrations get
# the same vehicle (``high_grip_vehicle``).
HIGH_GRIP = {"road.friction_coefficient": 10.0}


def high_grip_vehicle(directory):
    """The reference vehicle file on the ``HIGH_GRIP`` road, written into ``directory``."""
    from clutch_judder.model.vehicle import read_vehicle_text

    text = read_vehicle_text("reference")
    start = text.index("friction_coefficient = { value = ")
    end = text.index(",", start)
    path = directory / "high-grip.toml"
    path.write_text(text[:start] + "friction_coefficient = { value = 10.0" + text[end:],
                    encoding="utf-8")
    return path


def launch(material: str, overrides: dict | None = None, driver: DriverProfile = DRIVER):
    """(engagement, scores) of a short simulated launch of the reference vehicle (on the
    ``HIGH_GRIP`` road)."""
    vehicle = load_vehicle("reference", {**HIGH_GRIP, **(overrides or {})})
    law = load_material_file(MATERIALS / f"{material}.toml").law()
    eng = simulate(vehicle, law, driver, SETTINGS)
    return eng, score_take_up(eng)


def invoke(*args):
    return CliRunner().invoke(app, ["log", *map(str, args)])


def write_log(kind: str, path, signals):
    if kind == "csv":
        return write_csv(path.with_suffix(".csv"), signals)
    return write_mdf(path.with_suffix(".mf4" if kind == "mdf4" else ".mdf"), signals,
                     version="4.10" if kind == "mdf4" else "3.30")


@pytest.fixture(scope="module")
def runs():
    return {m: launch(m) for m in ("paper-mu043-flat", "paper-mu043-n004", "paper-mu043-n008",
                                   "paper-mu043-p008")}


@pytest.mark.parametrize("kind", ["mdf4", "mdf3", "csv"])
@pytest.mark.parametrize("material", ["paper-mu043-flat", "paper-mu043-n004",
                                      "paper-mu043-n008", "paper-mu043-p008"])
def test_the_score_of_a_logged_run_agrees_with_the_runs_scores(tmp_path, runs, kind, material):
    eng, truth = runs[material]
    log = write_log(kind, tmp_path / material, eng.signals)
    result = invoke("score", log, *SCORE_CHANNELS, "--out", tmp_path / "out")
    assert result.exit_code == 0, result.output
    assert "vehicle_accel_m_s2 <- 'AccX_Body' [g], 200 Hz" in result.output
    assert "gearbox_speed_rpm <- 'GbxInSpd' [rad/s], 100 Hz" in result.output
    table = pq.read_table(tmp_path / "out" / "scores.parquet")
    assert table.schema.names == result_schema().names and table.num_rows == 1
    row = table.to_pylist()[0]
    for name in ("takeup_start_s", "lockup_time_s"):
        assert abs(row[name] - truth[name]) <= TIME_TOL_S, name
    for name in ("dominant_frequency_hz", "gearbox_frequency_hz"):
        assert abs(row[name] - truth[name]) <= FREQ_TOL_HZ, name
    for name in ("amplitude_m_s2", "peak_amplitude_m_s2", "gearbox_amplitude_rpm"):
        assert row[name] == pytest.approx(truth[name], rel=AMPLITUDE_REL_TOL), name
    assert abs(row["growth_rate_1_s"] - truth["growth_rate_1_s"]) <= GROWTH_TOL_1_S
    assert row["judder_kind"] == truth["judder_kind"]
    assert all(math.isnan(row[name]) for name in ABSENT
               if result_schema().field(name).type == "double")
    page = (tmp_path / "out" / "log.html").read_text(encoding="utf-8")
    assert "data:image/png;base64," in page and "AccX_Body" in page


def test_user_text_in_a_log_is_escaped_on_its_page(tmp_path, runs):
    eng, _ = runs["paper-mu043-flat"]
    from tests.synthetic_logs import LOGGER, LoggerChannel
    evil = "<img src=x onerror=alert(1)>"
    accel = LoggerChannel(evil, "g", 200.0, 0.0, 0.003, "vehicle_accel_m_s2", 1 / 9.80665)
    log = write_mdf(tmp_path / "<b>evil.mf4", eng.signals, channels=(accel,) + LOGGER[1:3])
    result = invoke("score", log, "--accel", evil, *SCORE_CHANNELS[2:], "--out", tmp_path / "o")
    assert result.exit_code == 0, result.output
    page = (tmp_path / "o" / "log.html").read_text(encoding="utf-8")
    assert "<b>evil" not in page and "&lt;b&gt;evil" in page
    assert evil not in page and "&lt;img src=x onerror=alert(1)&gt;" in page


def test_compare_replays_the_logs_pedal_and_throttle(tmp_path, runs):
    """A replay of a run's own log (the same vehicle and material) gives the run back: the
    differences are the log's noise and sampling, within the score tolerances."""
    eng, truth = runs["paper-mu043-n004"]
    log = write_mdf(tmp_path / "launch.mf4", eng.signals)
    result = invoke("compare", log, "--material", "paper-mu043-n004", "--database", MATERIALS,
                    "--vehicle", high_grip_vehicle(tmp_path), *CHANNEL_OPTIONS,
                    "--out", tmp_path / "cmp")
    assert result.exit_code == 0, result.output
    assert "throttle 0.180" in result.output
    rows = pq.read_table(tmp_path / "cmp" / "scores.parquet").to_pylist()
    assert [r["run_id"] for r in rows] == ["launch", "launch__replay"]
    replayed = rows[1]
    assert abs(replayed["lockup_time_s"] - truth["lockup_time_s"]) <= TIME_TOL_S
    assert abs(replayed["dominant_frequency_hz"] - truth["dominant_frequency_hz"]) <= 0.02
    assert replayed["linear_frequency_hz"] == pytest.approx(truth["linear_frequency_hz"],
                                                            abs=0.02)
    assert "lock-up time" in result.output and "judder frequency" in result.output


# A throttle blip to 0.4 over the take-up (0.52-0.86 s): no ramp to a held level.
BLIP_DRIVER = dataclasses.replace(DRIVER, throttle_table_time_s=(0.0, 0.3, 0.55, 0.6, 0.75,
                                                                 0.8, 1.6),
                                  throttle_table_value=(0.0, 0.18, 0.18, 0.4, 0.4, 0.18, 0.18))


def test_a_replay_follows_the_logs_throttle_blip(tmp_path):
    """A launch with a throttle blip, logged (50 Hz throttle, 0.1 % noise) and replayed: the
    replayed throttle is the logged one and the engine speed the run's, through the blip
    (the ramp fitted before held 0.18 through it and missed the engine's rise); the scores
    are the run's within the score tolerances."""
    from clutch_judder.logs.reading import DRIVEN, ChannelNames, read_log
    from clutch_judder.logs.replay import replay

    eng, truth = launch("paper-mu043-n004", driver=BLIP_DRIVER)
    path = write_mdf(tmp_path / "blip.mf4", eng.signals)
    names = ChannelNames(*CHANNEL_OPTIONS[1::2])
    log = read_log(path, names, DRIVEN)
    vehicle = load_vehicle("reference", HIGH_GRIP)
    rep = replay(log, vehicle, load_material_file(MATERIALS / "paper-mu043-n004.toml").law())
    t, sim = eng.signals["time_s"], rep.engagement.signals
    during = (t > 0.6) & (t < 0.75)
    replayed_throttle = np.interp(t, sim["time_s"], sim["throttle"])
    # within a 50 Hz sample's share of the blip's 0.22-in-50-ms edges (the held 0.18 of a
    # ramp is 0.22 off)
    assert np.abs(replayed_throttle - eng.signals["throttle"])[t < 1.5].max() < 0.05
    assert replayed_throttle[during].min() > 0.38
    engine = np.interp(t, sim["time_s"], sim["engine_speed_rpm"])
    rise = eng.signals["engine_speed_rpm"][during].max() - eng.signals["engine_speed_rpm"][
        t < 0.55][-1]
    # the blip lifts the engine 64 rpm; the replay follows within 0.9 rpm (measured)
    assert rise > 40.0
    assert np.abs(engine - eng.signals["engine_speed_rpm"])[t < 1.5].max() < 0.05 * rise
    assert abs(rep.row["lockup_time_s"] - truth["lockup_time_s"]) <= TIME_TOL_S
    assert abs(rep.row["dominant_frequency_hz"] - truth["dominant_frequency_hz"]) <= 0.02


TRUE_ZETA = 0.06


def truth_factor(target_hz: float = 8.2) -> float:
    """The stiffness factor whose launch has its linear judder mode at ``target_hz``."""
    return brentq(lambda f: launch("paper-mu043-flat", {
        "calibration.post_gearbox_stiffness_factor": f,
        "damping.modal_damping_ratio": TRUE_ZETA})[1]["linear_frequency_hz"] - target_hz,
        1.0, 4.0, xtol=1e-5)


THROTTLES = (0.18, 0.22, 0.26)


@pytest.mark.parametrize("clamp_n", [5000.0, 5600.0])
def test_calibration_recovers_a_vehicle_made_to_judder_at_8_2_hz(tmp_path, clamp_n):
    """The truth: the reference vehicle with its mode moved to 8.2 Hz (stiffness factor),
    its modal damping 0.06 (reference 0.04) and, in the second case, a 12 % stronger clamp
    load (an earlier lock-up), logged on three launches (throttles 0.18-0.26, each log its
    own noise); the calibration starts from the reference vehicle.

    Three logs, because one is not enough for 0.1 Hz: the frequency measured on one noisy
    0.4 s window of a decaying 0.2 m/s^2 oscillation scatters by about 0.05 Hz (sd) with the
    noise (8.09-8.22 Hz over five seeds of the same launch, truth 8.18), and the calibration
    fits what is measured; the mean residual over the logs averages that scatter."""
    throttles = THROTTLES
    true = {"calibration.post_gearbox_stiffness_factor": truth_factor(),
            "damping.modal_damping_ratio": TRUE_ZETA, "actuation.clamp_load_nominal": clamp_n}
    logs, truths = [], []
    for i, throttle in enumerate(throttles):
        driver = DriverProfile(name="log", shape="linear", pedal_release_s=1.0,
                               throttle=throttle, throttle_ramp_s=0.3)
        eng, truth = launch("paper-mu043-flat", true, driver)
        logs.append(write_mdf(tmp_path / f"judder-8.2-{i}.mf4", eng.signals, seed=11 + i))
        truths.append(truth)
    out = tmp_path / "calibrated.toml"
    result = invoke("calibrate", *logs, "--material", "paper-mu043-flat", "--database",
                    MATERIALS, "--vehicle", high_grip_vehicle(tmp_path), "--out", out,
                    *CHANNEL_OPTIONS)
    assert result.exit_code == 0, result.output
    assert "converged" in result.output and "NOT converged" not in result.output
    fitted = load_vehicle(out)
    keys = list(true)
    assert parameter(fitted.parameters, keys[0]) == pytest.approx(true[keys[0]], rel=0.02)
    assert parameter(fitted.parameters, keys[1]) == pytest.approx(TRUE_ZETA, abs=0.005)
    assert parameter(fitted.parameters, keys[2]) == pytest.approx(clamp_n, rel=0.02)
    for truth, throttle in zip(truths, throttles):
        driver = DriverProfile(name="log", shape="linear", pedal_release_s=1.0,
                               throttle=throttle, throttle_ramp_s=0.3)
        _, again = launch("paper-mu043-flat", {k: parameter(fitted.parameters, k) for k in keys},
                          driver)
        assert abs(again["linear_frequency_hz"] - truth["linear_frequency_hz"]) <= 0.1
        assert abs(again["dominant_frequency_hz"] - truth["dominant_frequency_hz"]) <= 0.1
        assert abs(again["lockup_time_s"] - truth["lockup_time_s"]) <= 0.01
    source = fitted.sources[keys[0]]
    import hashlib
    assert all(hashlib.sha256(log.read_bytes()).hexdigest() in source for log in logs)
    assert "residuals" in source and "prior value 1.3747" in out.read_text(encoding="utf-8")
    changed = {k for k in keys
               if parameter(fitted.parameters, k) != parameter(load_vehicle().parameters, k)}
    assert (keys[2] in changed) == (clamp_n != 5000.0)


# --------------------------------------------------------------------------- bad logs

def _csv(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def _bad_time_csv(tmp_path):
    rows = ["time [s];AccX_Body [g];EngSpd [rpm];GbxInSpd [rad/s]"]
    rows += [f"{t:.3f};0,0;800;0" .replace(".", ",") for t in np.arange(0, 0.5, 0.005)]
    rows.insert(40, "0,100;0,0;800;0")
    return _csv(tmp_path / "time.csv", "\n".join(rows) + "\n")


@pytest.mark.parametrize("case, field, reason", [
    ("missing", "--gearbox-speed", "no channel named 'GbxInSpd'"),
    ("unit", "channel 'AccX_Body'", "unit 'km/h' is not an acceleration unit"),
    ("time", "channel 'AccX_Body'", "time is not strictly increasing"),
    ("no-takeup", None, "no take-up in the record"),
])
def test_a_bad_log_is_one_line_exit_2_and_nothing_written(tmp_path, runs, case, field, reason):
    eng, _ = runs["paper-mu043-flat"]
    from tests.synthetic_logs import LOGGER, LoggerChannel
    if case == "missing":
        log = write_mdf(tmp_path / "l.mf4", eng.signals, channels=LOGGER[:2])
    elif case == "unit":
        bad = LoggerChannel("AccX_Body", "km/h", 200.0, 0.0, 0.0, "vehicle_accel_m_s2", 1.0)
        log = write_mdf(tmp_path / "l.mf4", eng.signals, channels=(bad,) + LOGGER[1:3])
    elif case == "time":
        log = _bad_time_csv(tmp_path)
    else:   # the record starts after the take-up: the vehicle already moving
        late = {k: v[800:] for k, v in eng.signals.items()}
        late["time_s"] = late["time_s"] - late["time_s"][0]
        log = write_mdf(tmp_path / "l.mf4", late)
    result = invoke("score", log, *SCORE_CHANNELS, "--out", tmp_path / "out")
    assert result.exit_code == 2, result.output
    line = result.output.strip().splitlines()[-1]
    assert line.startswith(f"error: {log}") and reason in line
    assert field is None or f": {field}: " in line
    assert not (tmp_path / "out").exists()
