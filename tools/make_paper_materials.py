"""Generate the shipped material files: the paper's linear laws and two non-linear shapes.

Usage: python tools/make_paper_materials.py [--pivot-m-s 8.0] [--out materials/]

The numbers of the paper's sweep live here, beside their citation, and nowhere else:
Centea, Rahnejat & Menday 1999, Section 5 (mu0 = 0.43, dmu/dv = 0, +/-0.004 ... +/-0.016 s/m,
Figs. 5-6) and eq. 24 (Maucher's measured material, mu = 0.43 - 0.0075 v). The two non-linear
shapes and the mu(v, T, p) organic facing (organic-vtp, schema 2) are representative forms,
not measurements; their parameters are stated in each file's ``notes``. Existing files are
replaced: this script is what produces them.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from clutch_judder.materials.checks import MU_MAX, MU_MIN
from clutch_judder.materials.kinds import KIND_SURFACE
from clutch_judder.materials.material import Material
from clutch_judder.materials.toml_file import write_material
from clutch_judder.model.friction_surface import FrictionSurface

PAPER = "Centea, Rahnejat, Menday 1999"
PAPER_SUPPLIER = "Centea et al. 1999 (synthetic)"
MU0 = 0.43                                   # Section 5: constant-mu reference, Fig. 5a
SWEEP_GRADIENTS_S_M = (0.004, 0.008, 0.012, 0.016)   # Section 5, +/- each (Figs. 5b-e, 6a-d)
MAUCHER_GRADIENT_S_M = -0.0075               # eq. 24, Maucher [13]
LINEAR_GRID_M_S = tuple(5.0 * i for i in range(9))   # 0 ... 40 m/s; PCHIP is exact on a line
DIGITS = 10                                  # round tabulated values (drops 1e-17 float noise)

# Stribeck-like organic lining: mu = mu_c + (mu_s - mu_c) exp(-(v / v_s)^2) + g_v v.
STRIBECK = {"mu_s": 0.46, "mu_c": 0.38, "v_s_m_s": 0.8, "g_v_s_m": 0.001}
STRIBECK_GRID_M_S = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0,
                     2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0,
                     40.0)

# Low-speed negative gradient: mu = mu_1 + a (1 - v/v_k)^2 below v_k (C1 at v_k), and
# mu = mu_1 + g_hi (v - v_k)^2 / ((v - v_k) + w) above (slope rising from 0 to g_hi).
LOWSPEED = {"mu_1": 0.40, "a": 0.03, "v_k_m_s": 1.0, "g_hi_s_m": 0.001, "w_m_s": 4.0}
LOWSPEED_GRID_M_S = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.25,
                     1.5, 2.0, 3.0, 4.0, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)


def linear_law_points(mu0: float, gradient_s_m: float, pivot_m_s: float,
                      grid_m_s=LINEAR_GRID_M_S) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Grid points of mu = mu0 + g (v - pivot) that lie inside [MU_MIN, MU_MAX] [m/s], [-].

    A steep law leaves the physical range of a dry lining inside 0-40 m/s (at pivot 0,
    -0.016 s/m reaches mu = 0.05 at 23.75 m/s); the table then ends at the last grid point
    inside the range and the curve is held flat beyond it (FrictionCurve's rule).
    """
    points = [(v, round(mu0 + gradient_s_m * (v - pivot_m_s), DIGITS)) for v in grid_m_s]
    kept = [(v, mu) for v, mu in points if MU_MIN <= mu <= MU_MAX]
    return tuple(v for v, _ in kept), tuple(mu for _, mu in kept)


def stribeck_mu(v_m_s: float, mu_s: float, mu_c: float, v_s_m_s: float,
                g_v_s_m: float) -> float:
    """Stribeck-like mu(v) [-] at slip speed v [m/s] (Armstrong-Helouvry's form)."""
    return mu_c + (mu_s - mu_c) * math.exp(-((v_m_s / v_s_m_s) ** 2)) + g_v_s_m * v_m_s


def lowspeed_mu(v_m_s: float, mu_1: float, a: float, v_k_m_s: float, g_hi_s_m: float,
                w_m_s: float) -> float:
    """mu(v) [-] falling below v_k [m/s], flat then gently rising above it."""
    if v_m_s < v_k_m_s:
        return mu_1 + a * (1.0 - v_m_s / v_k_m_s) ** 2
    dv = v_m_s - v_k_m_s
    return mu_1 + g_hi_s_m * dv**2 / (dv + w_m_s)


# The sweep's laws pivot about the mean slip speed of the reference take-up: the driver holds
# the engine near 1400 rpm, so the clutch first grabs at about 17 m/s and the slip falls to 0
# at lock-up; its mean is about 8 m/s. Pivoting there keeps every lining's mean mu over the
# engagement at 0.43 ("gradients around 0.43", Section 5), so the sweep changes the slope of
# eq. 5 alone and not the mean torque capacity. At pivot 0 the positive-gradient linings
# would carry up to 0.70 at contact and the negative ones 0.16.
DEFAULT_PIVOT_M_S = 8.0


def _pivot_note(pivot_m_s: float) -> str:
    return (f"Pivot {pivot_m_s:g} m/s: mu = 0.43 + g (v - {pivot_m_s:g}). The paper writes its "
            "laws as mu = mu0 + g v (the form of eq. 24), i.e. pivot 0; the pivot is a "
            "modelling choice, not data: linear stability (eqs. 19-20) depends on the slope "
            "alone, but the pivot sets mu at the slip speed where the clutch first grabs, "
            "so a pivot at 0 gives positive-gradient linings a much higher mu at contact. "
            f"Pivoting at {DEFAULT_PIVOT_M_S:g} m/s, the reference take-up's mean slip speed, "
            "keeps each lining's mean mu over the engagement at 0.43, so the sweep varies the "
            "slope (eq. 5) and not the mean torque capacity.")


def _range_note(speeds: tuple[float, ...]) -> str:
    if speeds[0] == LINEAR_GRID_M_S[0] and speeds[-1] == LINEAR_GRID_M_S[-1]:
        return ""
    return (f" Outside {speeds[0]:g}-{speeds[-1]:g} m/s the law leaves the physical range "
            f"[{MU_MIN:g}, {MU_MAX:g}] of a dry lining, so the table stops at the last grid "
            "point inside it and mu is held flat beyond (FrictionCurve's rule).")


def sweep_material(gradient_s_m: float, pivot_m_s: float) -> Material:
    """One material of the paper's Section 5 sweep (gradient 0 is the flat reference)."""
    if gradient_s_m == 0.0:
        material_id, name = "paper-mu043-flat", "Paper sweep, constant mu = 0.43"
        source = f"{PAPER}, Section 5, Fig. 5a (constant mu = 0.43)"
    else:
        sign = "p" if gradient_s_m > 0 else "n"
        material_id = f"paper-mu043-{sign}{round(abs(gradient_s_m) * 1000):03d}"
        name = f"Paper sweep, dmu/dv = {gradient_s_m:+g} s/m"
        figure = "Fig. 5b-e" if gradient_s_m > 0 else "Fig. 6a-d"
        source = f"{PAPER}, Section 5, {figure} (mu0 = 0.43, dmu/dv = {gradient_s_m:+g} s/m)"
    speeds, mu = linear_law_points(MU0, gradient_s_m, pivot_m_s)
    return Material(
        id=material_id, name=name, supplier=PAPER_SUPPLIER, grade="linear law", revision="1",
        source=source,
        test_conditions="not measured: a synthetic linear law of the paper's simulation sweep",
        notes=_pivot_note(pivot_m_s) + _range_note(speeds), mu_static=None,
        speed_m_s=speeds, mu=mu)


def maucher_material() -> Material:
    """Maucher's measured lining, eq. 24 as printed: mu = 0.43 - 0.0075 v."""
    speeds, mu = linear_law_points(MU0, MAUCHER_GRADIENT_S_M, 0.0)
    return Material(
        id="maucher-n0075", name="Maucher's measured lining, dmu/dv = -0.0075 s/m",
        supplier="Maucher [13], via Centea et al. 1999", grade="linear fit to measurement",
        revision="1", source=f"{PAPER}, Section 5, eq. 24 (Maucher [13])",
        test_conditions="measured by Maucher [13]; the paper gives no test conditions",
        notes=("Eq. 24 as printed, pivot 0 m/s (mu = 0.43 at v = 0): this is a measured law, so "
               "the sweep's --pivot-m-s is not applied to it." + _range_note(speeds)),
        mu_static=None, speed_m_s=speeds, mu=mu)


def stribeck_material() -> Material:
    """A representative Stribeck-like organic lining (not a measurement)."""
    mu = tuple(round(stribeck_mu(v, **STRIBECK), DIGITS) for v in STRIBECK_GRID_M_S)
    return Material(
        id="stribeck-organic", name="Representative organic lining, Stribeck-like",
        supplier="representative shape (no supplier)", grade="non-linear, Stribeck-like",
        revision="1",
        source=("representative shape after the Stribeck friction literature reviewed by "
                f"Armstrong-Helouvry, refs [7, 8] of {PAPER}; not a measurement"),
        test_conditions="not measured: an illustrative curve for testing the tool",
        notes=("mu = mu_c + (mu_s - mu_c) exp(-(v/v_s)^2) + g_v v with mu_s = 0.46, mu_c = "
               "0.38, v_s = 0.8 m/s, g_v = 0.001 s/m: mu falls from a static peak at low slip "
               "(negative dmu/dv, judder-prone near lock-up) to a minimum near 2 m/s, then "
               "rises gently. Dense points below 4 m/s where it bends."),
        mu_static=STRIBECK["mu_s"], speed_m_s=STRIBECK_GRID_M_S, mu=mu)


def lowspeed_material() -> Material:
    """A representative lining with a negative gradient only below 1 m/s (not a measurement)."""
    mu = tuple(round(lowspeed_mu(v, **LOWSPEED), DIGITS) for v in LOWSPEED_GRID_M_S)
    return Material(
        id="lowspeed-negative", name="Representative lining, negative dmu/dv below 1 m/s",
        supplier="representative shape (no supplier)", grade="non-linear, low-speed negative",
        revision="1",
        source=(f"representative shape after Kani et al., ref [12] of {PAPER}: a negative "
                "dmu/dv at low slip speed is the judder-prone case; not a measurement"),
        test_conditions="not measured: an illustrative curve for testing the tool",
        notes=("mu = 0.40 + 0.03 (1 - v/1)^2 below 1 m/s (dmu/dv = -0.06 s/m at v = 0, 0 at "
               "1 m/s), then 0.40 + 0.001 (v-1)^2 / ((v-1) + 4) above (flat at 1 m/s, slope "
               "rising towards +0.001 s/m). Only the last moments before lock-up see the "
               "negative gradient. Dense points below 2 m/s."),
        mu_static=None, speed_m_s=LOWSPEED_GRID_M_S, mu=mu)



# ------------------------------------------------------------------ mu(v, T, p) material
# A synthetic organic dry-clutch facing on a slip speed x interface temperature x contact
# pressure grid. Its form and every parameter live here and in the file's ``notes``; it is
# modelled on the trends published for dry organic facings measured on pin-on-disc and
# clutch rigs, not copied from any one data set:
#
# - mu ~0.38-0.42 cold, a slight rise to ~150 C, then fade: mu falls sharply above 250-300 C,
#   which Pisaturo & Senatore ("Simulation of engagement control in automotive dry-clutch and
#   temperature field analysis through finite element model", Applied Thermal Engineering,
#   2016) attribute to the decomposition of the facing's phenolic resin;
# - mu falling with slip speed and with contact temperature, as measured on a pin-on-disc
#   tribometer for a dry clutch lining by Humphrey, Gkinis, Morris, Leighton, Rahmani &
#   Rahnejat ("Clutch lining frictional characteristics under thermal tribodynamic
#   conditions", Powertrain Modelling and Control, Loughborough 2016): a negative dmu/dv at
#   low slip (the judder driver) that deepens as the facing fades;
# - mu falling slightly with contact pressure (a few per cent over 0.02-1 MPa).
#
# mu(v, T, p) = mu_T(T) (1 - s_T(T) (1 - exp(-v / v_s))) (1 - k_p (p - p_0)), with mu_T and
# s_T tabulated at the temperature nodes (below) and v_s, k_p, p_0 constants.

VTP_SPEEDS_M_S = (0.0, 1.0, 2.0, 4.0, 7.0, 10.0, 14.0, 18.0)  # reference take-up: ~17
VTP_TEMPERATURES_C = (20.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0)
VTP_PRESSURES_MPA = (0.02, 0.2, 0.5, 1.0)  # the sign-off campaign: ~0.035-0.13 MPa
# level of mu at each temperature node [-]: flat to ~200 C, fade above 250 C
VTP_MU_T = (0.40, 0.41, 0.42, 0.41, 0.37, 0.30, 0.24)
# fractional fall of mu from v = 0 to high slip at each temperature node [-]
VTP_S_T = (0.012, 0.010, 0.010, 0.020, 0.045, 0.080, 0.100)
VTP_V_S_M_S = 2.0              # slip speed over which the low-speed fall happens [m/s]
VTP_K_P_PER_MPA = 0.04         # relative fall of mu per MPa of contact pressure [1/MPa]
VTP_P_0_MPA = VTP_PRESSURES_MPA[0]
VTP_DIGITS = 6


def organic_vtp_mu(v: float, t_index: int, p: float) -> float:
    """The synthetic law at slip speed v [m/s], temperature node t_index, pressure p [MPa]."""
    fall = VTP_S_T[t_index] * (1.0 - math.exp(-v / VTP_V_S_M_S))
    pressure = 1.0 - VTP_K_P_PER_MPA * (p - VTP_P_0_MPA)
    return round(VTP_MU_T[t_index] * (1.0 - fall) * pressure, VTP_DIGITS)


def organic_vtp_material() -> Material:
    """The mu(v, T, p) organic facing (schema 2, kind surface): synthetic, see above."""
    grid = tuple(tuple(tuple(organic_vtp_mu(v, i, p) for v in VTP_SPEEDS_M_S)
                       for p in VTP_PRESSURES_MPA) for i in range(len(VTP_TEMPERATURES_C)))
    surface = FrictionSurface(VTP_SPEEDS_M_S, VTP_TEMPERATURES_C, VTP_PRESSURES_MPA, grid)
    notes = (
        "Synthetic (every number generated by tools/make_paper_materials.py): "
        "mu = mu_T(T) (1 - s_T(T) (1 - exp(-v / 2 m/s))) (1 - 0.04/MPa (p - 0.02 MPa)), "
        f"mu_T = {VTP_MU_T} and s_T = {VTP_S_T} at T = {VTP_TEMPERATURES_C} C. Modelled "
        "on the trends published for dry organic facings: flat mu to ~200 C, sharp fade "
        "above 250 C, a "
        "negative low-slip gradient that deepens as the facing fades, mu falling slightly "
        "with pressure. Not a measurement of any supplier's lining. Static mu: mu at v = 0 "
        "at the run's temperature and pressure.")
    return Material(
        id="organic-vtp", name="Organic facing, mu(v, T, p) with high-temperature fade",
        supplier="synthetic (clutch-judder)", grade="organic, resin-bonded (representative)",
        revision="1",
        source="synthetic; trends after Humphrey et al. 2016 (pin-on-disc, mu falls with "
               "slip speed and contact temperature) and Pisaturo & Senatore 2016 (sharp fall "
               "above 250-300 C, resin decomposition); tools/make_paper_materials.py",
        test_conditions="not measured: a synthetic grid of v 0-18 m/s x T 20-350 C x "
                        "p 0.02-1 MPa in the form of a pin-on-disc rig export",
        notes=notes, mu_static=None, speed_m_s=VTP_SPEEDS_M_S, mu=surface.node_mu(0, 0),
        kind=KIND_SURFACE, surface=surface)


def all_materials(pivot_m_s: float) -> list[Material]:
    """Every shipped material, for a given pivot of the paper's sweep [m/s]."""
    gradients = (0.0,) + SWEEP_GRADIENTS_S_M + tuple(-g for g in SWEEP_GRADIENTS_S_M)
    return ([sweep_material(g, pivot_m_s) for g in gradients]
            + [maucher_material(), stribeck_material(), lowspeed_material(),
               organic_vtp_material()])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pivot-m-s", type=float, default=DEFAULT_PIVOT_M_S,
                        help="slip speed [m/s] about which the sweep's linear laws pivot")
    parser.add_argument("--out", type=Path, default=Path("materials"),
                        help="directory to write <id>.toml files into")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for material in all_materials(args.pivot_m_s):
        print(write_material(material, args.out / f"{material.id}.toml", overwrite=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
