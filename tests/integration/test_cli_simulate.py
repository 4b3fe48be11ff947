"""``clutch-judder simulate`` end to end: time series, figure, summary, bad input."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from clutch_judder.simulation.engagement import COLUMNS
from tests.integration.cli_support import invoke
from tests.paths import MATERIALS

# A 1.5 s release (1.0 s until issue 19: with the tyres' grip that take-up locks before 1.5 cycles
# of the band's low edge, so it has no dominant frequency to print).
QUICK_DRIVER = ["--pedal-release-s", "1.5", "--throttle-ramp-s", "0.3", "--duration-s", "1.6",
                "--rate-hz", "500"]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("simulate") / "flat"
    result = invoke("simulate", "paper-mu043-flat", "--database", MATERIALS, *QUICK_DRIVER,
                    "--out", out)
    assert result.exit_code == 0, result.output
    return result, out


def test_simulate_writes_the_time_series_with_units_and_provenance(simulated):
    _, out = simulated
    table = pq.read_table(out / "timeseries.parquet")
    assert table.column_names == list(COLUMNS)
    assert table.num_rows == 801
    assert table.schema.field("clamp_load_n").metadata[b"unit"] == b"N"
    provenance = json.loads(table.schema.metadata[b"clutch_judder"])
    assert provenance["material_sha256"].keys() == {"paper-mu043-flat"}
    assert provenance["simulate"]["driver"]["pedal_release_s"] == 1.5
    assert provenance["simulate"]["simulation"]["output_rate_hz"] == 500.0
    frame = table.to_pandas()
    assert frame["clamp_load_n"].max() > 0 and set(frame["stuck"].unique()) == {0, 1}


# matplotlib's default colours of the figure's four data lines (report/figures.py
# _history_parts), top panel to bottom: engine speed, disc speed, clamp load, acceleration.
LINE_RGB = {"engine": (31, 119, 180), "disc": (148, 103, 189), "clamp": (44, 160, 44),
            "accel": (214, 39, 40)}


def test_simulate_draws_the_engagement_png(simulated):
    # The file decodes to the stated 8 x 7 in at 100 dpi, and each panel holds its data
    # line: a line's colour appears in its own horizontal band, the bands top to bottom in
    # the panels' order (an empty or undrawn panel has no pixel of its colour).
    import numpy as np
    from PIL import Image

    path = simulated[1] / "engagement.png"
    assert path.read_bytes().startswith(PNG_SIGNATURE)
    with Image.open(path) as image:
        image.load()
        assert image.format == "PNG" and image.size == (800, 700)
        pixels = np.asarray(image.convert("RGB")).astype(int)
    assert (pixels.sum(axis=-1) < 3 * 250).mean() > 0.02        # not a blank canvas
    rows = {}
    for name, rgb in LINE_RGB.items():
        hit = np.abs(pixels - np.array(rgb)).sum(axis=-1) < 40
        assert hit.sum() > 100, name                            # a drawn line, not a dot
        ys = np.flatnonzero(hit.any(axis=1))
        rows[name] = (ys.min(), ys.max())
    bands = list(rows.values())
    assert all(upper[1] < lower[0] for upper, lower in zip(bands, bands[1:])), rows


def test_the_summary_agrees_with_the_archived_time_series(simulated):
    # The printed numbers are read back from timeseries.parquet by their definitions
    # (README "Results columns"): first transmitted torque, the disc held at the engine's
    # speed from lock-up to the end, the largest clamp load in the slip window, the hottest
    # interface sample.
    import numpy as np

    result, out = simulated
    summary = dict(line.split(":", 1) for line in result.stdout.splitlines())
    ts = pq.read_table(out / "timeseries.parquet").to_pandas()
    t = ts["time_s"].to_numpy()
    start_s = float(summary["take-up start"].split()[0])
    lock_s = float(summary["lock-up"].split()[0])
    i0 = int(np.argmin(np.abs(t - start_s)))
    i1 = int(np.argmin(np.abs(t - lock_s)))
    assert t[i0] == pytest.approx(start_s, abs=5e-4) and t[i1] == pytest.approx(lock_s, abs=5e-4)
    torque = ts["friction_torque_nm"].abs().to_numpy()
    assert torque[:i0].max() <= 1.0 < torque[i0]               # nothing carried before it
    engine, disc = ts["engine_speed_rpm"].to_numpy(), ts["disc_speed_rpm"].to_numpy()
    assert (engine[i1:] == disc[i1:]).all() and (ts["stuck"].to_numpy()[i1:] == 1).all()
    assert engine[i1 - 1] - disc[i1 - 1] > 0.0                  # slipping just before
    clamp = ts["clamp_load_n"].to_numpy()[i0:i1 + 1]
    assert float(summary["peak clamp load"].split()[0]) == pytest.approx(clamp.max(), abs=0.5)
    assert float(summary["peak interface temp."].split()[0]) == pytest.approx(
        ts["interface_temperature_c"].max(), abs=0.05)


def test_simulate_prints_a_one_screen_summary(simulated):
    result, out = simulated
    summary = dict(line.split(":", 1) for line in result.stdout.splitlines())
    for key in ("verdict", "take-up start", "lock-up", "dominant frequency",
                "amplitude (envelope mean)", "envelope at end", "growth rate",
                "contact transient", "peak clamp load",
                "linear judder mode", "damping ratio", "critical dmu/dv", "margin to critical",
                "self-excited", "stability", "solver", "wall time", "energy balance"):
        assert key in summary, key
    assert "; band-passed peak " in summary["amplitude (envelope mean)"]  # both measures named
    # the stability sentence says what decided the damping ratio (issue 18)
    assert summary["stability"].strip().startswith(("grows at", "self-excited for", "damped"))
    assert "least stable, at" in summary["damping ratio"]
    frequency_hz = float(summary["dominant frequency"].split()[0])
    assert 5.0 <= frequency_hz <= 20.0
    assert summary["lock-up"].strip().endswith(" s")  # this take-up locks up
    assert "Jacobians" in summary["solver"] and "lock 1" in summary["solver"]
    assert summary["time series"].strip() == str(out / "timeseries.parquet")
    assert len(result.stdout.splitlines()) <= 24


@pytest.mark.parametrize("args, option", [
    (["paper-mu043-nope"], "MATERIAL"),
    (["paper-mu043-flat", "--duration-s", "0.5", "--pedal-release-s", "1.0"], "--duration-s"),
    (["paper-mu043-flat", "--throttle", "1.5"], "--throttle"),
    (["paper-mu043-flat", "--shape", "sideways"], "--shape"),
    (["paper-mu043-flat", "--vehicle", "no-such-vehicle.toml"], "no-such-vehicle.toml"),
    # issue 21: bounded before work (each passed, then failed with a MemoryError)
    (["paper-mu043-flat", "--duration-s", "1e6"], "--duration-s: 1e+06 s exceeds the limit"),
    (["paper-mu043-flat", "--rate-hz", "1e9"], "--rate-hz: 1e+09 Hz exceeds the limit"),
    (["paper-mu043-flat", "--duration-s", "500", "--rate-hz", "50000"], "samples per run"),
    (["paper-mu043-flat", "--pedal-release-s", "1e-300"], "--pedal-release-s: 1e-300 s"),
    (["paper-mu043-flat", "--throttle-ramp-s", "1.7e308"], "--throttle-ramp-s: 1.7e+308 s"),
])
def test_bad_simulate_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, option):
    out = tmp_path / "out"
    result = invoke("simulate", *args, "--database", MATERIALS, "--out", out)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and option in lines[0], lines
    assert not out.exists()


def test_simulate_takes_a_material_file_path(tmp_path):
    result = invoke("simulate", MATERIALS / "paper-mu043-p008.toml", *QUICK_DRIVER,
                    "--out", tmp_path / "p008")
    assert result.exit_code == 0, result.output
    assert "paper-mu043-p008" in result.stdout
    assert (tmp_path / "p008" / "engagement.png").is_file()
