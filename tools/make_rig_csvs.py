"""Generate the synthetic rig CSV exports under tests/data/rig/ (issue 11's import matrix).

Usage: python tools/make_rig_csvs.py [--out tests/data/rig]

Two kinds of file, all synthetic (no rig measured them):

* format cases: short literal texts, one per way rigs write their exports (comma; semicolon
  with decimal comma; tab; rpm; km/h; a descending sweep; an up/down sweep with repeats;
  extra temperature/pressure columns; columns a default cannot name). They are written here
  verbatim, so tests/unit/test_rigcsv.py can state the expected values by hand.
* supplier curves: a straight line mu = mu0 + g v at RIG_SPEEDS_M_S (21 points, dense below
  2 m/s as rigs measure) plus seeded normal scatter of SIGMA_MU, rounded to the rig's 1e-4
  resolution, with one noisy pair below 0.1 m/s (+PAIR_MU at 0.05 m/s, -PAIR_MU at 0.1 m/s):
  the case of issue 11. ``good-lining.csv`` rises (+0.0025 s/m), ``negative-lining.csv``
  falls (-0.004 s/m).

Existing files are replaced: this script is what produces them (a test checks they agree).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

RIG_SPEEDS_M_S = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0,
                  10.0, 12.0, 14.0, 16.0, 18.0, 20.0)
SIGMA_MU = 0.002            # issue 11: "realistic measurement scatter (sigma 0.002 in mu)"
PAIR_MU = 0.004             # the noisy pair: 2 sigma up, then 2 sigma down, 0.05 m/s apart
RESOLUTION_MU = 1e-4
SUPPLIER_CURVES = {         # file stem: (mu at 0 [-], slope [s/m], seed)
    "good-lining": (0.40, 0.0025, 11),
    "negative-lining": (0.47, -0.004, 12),
}

FORMAT_CASES = {
    "comma.csv": """\
# rig: pin-on-disc PD-2, 20 C, 1.0 MPa
slip speed [m/s],mu [-]
0.0,0.420
0.5,0.415
1.0,0.418
2.0,0.425
""",
    "semicolon-decimal-comma.csv": """\
# Prüfstand RP-7; Temperatur 80 °C
Geschwindigkeit [m/s];Reibwert [-]
0,0;0,401
0,5;0,398
1,5;0,404
3,0;0,409
""",
    "tab.csv": "# tab separated\nv (m/s)\tCOF\n0.1\t0.38\n0.2\t0.381\n0.4\t0.383\n",
    "rpm.csv": """\
# speeds in rpm of the disc; mean friction radius 0.1 m
speed (rpm),mu
30,0.41
60,0.412
90,0.414
600,0.42
""",
    "kmh.csv": "speed [km/h];mu [-]\n0;0.40\n3.6;0.41\n36;0.43\n",
    "descending.csv": "slip speed [m/s],mu\n10,0.44\n5,0.42\n1,0.41\n0,0.40\n",
    "updown-repeats.csv": """\
# up sweep, down sweep, then a repeat of the up sweep
slip speed [m/s],mu [-]
0.5,0.400
1.0,0.404
2.0,0.410
1.0,0.402
0.5,0.399
0.5,0.401
1.0,0.405
""",
    "temperature.csv": """\
# disc temperature measured at 1 mm depth
time [s],disc temperature [°C],slip speed [m/s],friction coefficient [-],pressure [bar]
0.0,21.5,0.5,0.39,10
1.0,22.0,1.0,0.40,10
2.0,23.4,2.0,0.41,11
""",
    "named-columns.csv": "Run;Slip Speed (m/s);Mu Kin [-];Mu Static [-]\n"
                         "1;0,2;0,40;0,45\n1;0,4;0,41;0,46\n1;0,8;0,42;0,47\n",
}


def supplier_csv(mu0: float, slope_s_m: float, seed: int) -> str:
    """CSV text of a straight-line lining with seeded scatter and the noisy pair."""
    speeds = np.array(RIG_SPEEDS_M_S)
    mu = mu0 + slope_s_m * speeds + np.random.default_rng(seed).normal(0.0, SIGMA_MU,
                                                                       speeds.size)
    mu[1] += PAIR_MU
    mu[2] -= PAIR_MU
    digits = int(round(-np.log10(RESOLUTION_MU)))
    rows = "".join(f"{v:g},{m:.{digits}f}\n" for v, m in zip(speeds, mu))
    header = (f"# synthetic rig export: mu = {mu0:g} {slope_s_m:+g} v, scatter sigma "
              f"{SIGMA_MU:g} (seed {seed}), noisy pair at 0.05/0.1 m/s\n"
              "# test conditions: synthetic, 100 C, 1.0 MPa\n"
              "slip speed [m/s],mu [-]\n")
    return header + rows


def all_files() -> dict[str, str]:
    """File name -> text of every file this script writes."""
    files = dict(FORMAT_CASES)
    for stem, (mu0, slope, seed) in SUPPLIER_CURVES.items():
        files[f"{stem}.csv"] = supplier_csv(mu0, slope, seed)
    return files


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parents[1] / "tests" / "data" / "rig")
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    for name, text in all_files().items():
        (out / name).write_text(text, encoding="utf-8")
        print(out / name)


if __name__ == "__main__":
    main()
