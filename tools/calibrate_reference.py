"""Calibrate the reference vehicle to the two facts the paper measured: 7 Hz and 4.5 mm.

1. The judder frequency (Section 5, 7 Hz).

NOTES.md contradiction 3: read plainly, Tables 1 and 3 put the first slipping-clutch mode well
below the 7 Hz that the paper simulated and measured. This script finds the one factor on the
driveshaft, half-shaft and tyre stiffnesses (``calibration.post_gearbox_stiffness_factor``)
that puts the undamped first elastic mode of the slipping driveline at the target, and prints
it; the value is then written into ``data/vehicles/reference.toml`` by hand, with this script
named as its source.

2. The plate travel (Section 4: the 5 s pedal release "allow[s] a translational displacement
of the pressure plate by 4.5 mm"). The paper gives no pedal travel or ratios; with the ratios
and compliances of the file, this finds the pedal travel (``actuation.pedal_travel``) for
which the static plate position moves 4.5 mm between pedal pressed and released.

Run: ``python tools/calibrate_reference.py [--target-hz 7.0] [--plate-travel-mm 4.5]``.
"""

from __future__ import annotations

import argparse

from scipy.optimize import brentq

from clutch_judder.model.actuation import build_axial_chain
from clutch_judder.model.driveline import build_driveline, mass_stiffness_damping
from clutch_judder.model.linear import undamped_frequencies_hz
from clutch_judder.model.vehicle import load_vehicle

KEY = "calibration.post_gearbox_stiffness_factor"
PEDAL_KEY = "actuation.pedal_travel"


def first_slipping_mode_hz(factor: float) -> float:
    """Undamped first elastic mode [Hz] of the slipping driveline for a stiffness factor."""
    dl = build_driveline(load_vehicle(overrides={KEY: factor}).parameters)
    M, K, _ = mass_stiffness_damping(dl, dl.damper.k2_pos, locked=False)
    freqs = undamped_frequencies_hz(M, K)
    return float(freqs[freqs > 0.05][0])


def plate_travel_mm(pedal_travel_mm: float) -> float:
    """Static plate travel [mm] between pedal fully pressed and released."""
    chain = build_axial_chain(
        load_vehicle(overrides={PEDAL_KEY: pedal_travel_mm}).parameters.actuation)
    pressed = chain.static_state(chain.stroke_m)[1]
    released = chain.static_state(0.0)[1]
    return (pressed - released) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target-hz", type=float, default=7.0)
    parser.add_argument("--plate-travel-mm", type=float, default=4.5)
    args = parser.parse_args()
    plain = first_slipping_mode_hz(1.0)
    factor = brentq(lambda f: first_slipping_mode_hz(f) - args.target_hz, 0.2, 20.0, xtol=1e-6)
    print(f"first slipping mode with Table 3 as published: {plain:.3f} Hz")
    print(f"{KEY} = {factor:.4f} -> {first_slipping_mode_hz(factor):.4f} Hz")
    pedal = brentq(lambda p: plate_travel_mm(p) - args.plate_travel_mm, 60.0, 250.0, xtol=1e-3)
    print(f"{PEDAL_KEY} = {pedal:.1f} mm -> plate travel {plate_travel_mm(round(pedal, 1)):.3f} mm")


if __name__ == "__main__":
    main()
