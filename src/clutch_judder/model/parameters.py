"""The vehicle's parameters as a tree of small typed records, each unit declared once.

One frozen dataclass per section of a vehicle file (``[actuation]`` -> ``Actuation``), one
field per entry. A field declares, in its metadata, the unit the FILE states for it (``"mm"``
for ``actuation.pedal_travel``), its sign and range rules and a description; the value it
holds is in SI (the file's number times ``UNIT_TO_SI[unit]``; temperatures stay in degC).
Tables (PCHIP abscissae and ordinates, engine orders) are ``tuple[float, ...]``.

Everything that lists keys and units is derived from these records: the loader's schema
(``model/vehicle.py``: ``SCHEMA``, the table keys, the sign, whole-number and range rules,
the optional entries), and the dotted-key view ``parameter(p, "actuation.clamp_load_nominal")``
that overrides, sources and tests name a parameter by. The physics reads attributes
(``p.actuation.clamp_load_nominal``); a misspelt one is an ``AttributeError``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Iterator

# Factor from each accepted unit to SI.
UNIT_TO_SI = {
    "-": 1.0, "kg": 1.0, "kg m^2": 1.0, "m": 1.0, "mm": 1e-3, "m^2": 1.0, "kg/m^3": 1.0,
    "m/s": 1.0, "m/s^2": 1.0, "N": 1.0, "N m": 1.0, "N/mm": 1e3, "N s/m": 1.0, "s": 1.0,
    "Hz": 1.0, "deg": math.pi / 180.0, "rad/s": 1.0, "rpm": math.pi / 30.0,
    "N m/deg": 180.0 / math.pi, "N m/rpm": 30.0 / math.pi,
    # temperatures stay in degC (an offset unit, no factor makes it SI): the thermal model
    # and every temperature column work in degC
    "degC": 1.0, "J/(kg K)": 1.0, "W/(m K)": 1.0, "W/K": 1.0, "W s^0.5/(m^2 K)": 1.0,
}

# Sign rules of a scalar (the loader's ``_check_physics``).
POSITIVE, NON_NEGATIVE, ANY_SIGN = "positive", "non-negative", "any sign"


def quantity(unit: str, description: str, *, sign: str = POSITIVE,
             within: tuple[float, float, bool] | None = None, whole: bool = False,
             absent: tuple[Any, str] | None = None):
    """A scalar field: its file ``unit``, what it is, and the loader's rules for it.

    ``sign``: POSITIVE (the default), NON_NEGATIVE (zero is physical) or ANY_SIGN;
    ``within``: (lowest, highest, highest allowed) in SI; ``whole``: a count; ``absent``:
    (value in ``unit``, source) a file may leave the entry out with (the feature off).
    """
    return _declared(unit, description=description, table=False, sign=sign, within=within,
                     whole=whole, absent=absent)


def table(unit: str, description: str, *, absent: tuple[Any, str] | None = None):
    """A table field (a list of at least two numbers in the file): unit and description."""
    return _declared(unit, description=description, table=True, sign=ANY_SIGN, within=None,
                     whole=False, absent=absent)


def _declared(unit: str, **metadata):
    """A dataclass field (no default: a record must be given every value) with its file
    ``unit`` and the loader's rules in its metadata."""
    if unit not in UNIT_TO_SI:
        raise ValueError(f"unknown unit {unit!r} (add its factor to UNIT_TO_SI)")
    return field(metadata={"unit": unit, **metadata})


@dataclass(frozen=True)
class GearRatios:
    """``[driveline]``: the ratios that refer the driveline to the input shaft (eqs. 21-22)."""

    gear_ratio: float = quantity("-", "first gear ratio")
    final_drive_ratio: float = quantity("-", "final drive ratio")


@dataclass(frozen=True)
class Inertias:
    """``[inertia]``: physical inertias of Table 1 [kg m^2], referred by the model."""

    crankshaft: float = quantity("kg m^2", "crankshaft")
    flywheel: float = quantity("kg m^2", "flywheel")
    cover: float = quantity("kg m^2", "clutch cover")
    pressure_plate: float = quantity("kg m^2", "pressure plate")
    friction_disc: float = quantity("kg m^2", "friction disc")
    hub: float = quantity("kg m^2", "damper hub", sign=NON_NEGATIVE)
    input_shaft: float = quantity("kg m^2", "gearbox input shaft (turns with the hub)")
    gearbox: float = quantity("kg m^2", "gearbox (at input speed)")
    differential: float = quantity("kg m^2", "differential (behind the gear ratio)")
    wheels: float = quantity("kg m^2", "wheels (behind the overall ratio)")
    vehicle: float = quantity("kg m^2", "the vehicle's mass as m r^2 at the wheel")


@dataclass(frozen=True)
class VehicleBody:
    """``[vehicle]``: mass and road load."""

    mass: float = quantity("kg", "vehicle mass")
    rolling_resistance_coefficient: float = quantity("-", "rolling resistance coefficient",
                                                     sign=NON_NEGATIVE)
    rolling_resistance_speed: float = quantity("m/s", "speed of the tanh build-up of rolling "
                                                      "resistance")
    grade: float = quantity("-", "road grade (rise over run; > 0 uphill)", sign=ANY_SIGN)
    drag_area: float = quantity("m^2", "aerodynamic drag area Cd A", sign=NON_NEGATIVE)
    air_density: float = quantity("kg/m^3", "air density", sign=NON_NEGATIVE)
    gravity: float = quantity("m/s^2", "gravitational acceleration")


@dataclass(frozen=True)
class ShaftStiffnesses:
    """``[stiffness]``: physical torsional stiffnesses of Table 3 [N m/rad in SI]."""

    gearbox: float = quantity("N m/deg", "gearbox (ratio 1)")
    driveshaft: float = quantity("N m/deg", "driveshaft (behind the gear ratio)")
    half_shafts: float = quantity("N m/deg", "half-shafts (behind the overall ratio)")
    tyres: float = quantity("N m/deg", "tyres' longitudinal compliance as a torsional spring")


@dataclass(frozen=True)
class Calibration:
    """``[calibration]``: factors fitted to the paper's judder frequency."""

    post_gearbox_stiffness_factor: float = quantity("-", "scales the stiffnesses behind the "
                                                         "gearbox")


@dataclass(frozen=True)
class Damping:
    """``[damping]``: stiffness-proportional damping of the shafts."""

    modal_damping_ratio: float = quantity("-", "modal damping ratio at reference_frequency",
                                          sign=NON_NEGATIVE, within=(0.0, 1.0, False))
    reference_frequency: float = quantity("Hz", "frequency of that damping ratio")


@dataclass(frozen=True)
class Lining:
    """``[lining]``: the clutch facing's annulus."""

    outer_radius: float = quantity("m", "outer radius of the facing")
    inner_radius: float = quantity("m", "inner radius of the facing")
    friction_faces: float = quantity("-", "number of friction faces", whole=True)

    @property
    def area_m2(self) -> float:
        """Area of one friction face [m^2]: pi (Ro^2 - Ri^2)."""
        return math.pi * (self.outer_radius ** 2 - self.inner_radius ** 2)


@dataclass(frozen=True)
class Damper:
    """``[damper]``: the disc-hub torsional damper, eq. 23 (two stages each way)."""

    k1_positive: float = quantity("N m/deg", "drive side, first-stage stiffness")
    k2_positive: float = quantity("N m/deg", "drive side, second-stage stiffness")
    knee_positive: float = quantity("deg", "drive side, first-stage travel")
    k1_negative: float = quantity("N m/deg", "coast side, first-stage stiffness")
    k2_negative: float = quantity("N m/deg", "coast side, second-stage stiffness")
    knee_negative: float = quantity("deg", "coast side, first-stage travel")
    hysteresis_torque: float = quantity("N m", "hysteresis friction torque", sign=NON_NEGATIVE)
    hysteresis_speed: float = quantity("rad/s", "width of the smooth sign of that friction")


@dataclass(frozen=True)
class Actuation:
    """``[actuation]``: pedal -> cable -> lever -> bearing -> diaphragm -> plate -> cushion."""

    pedal_travel: float = quantity("mm", "full pedal travel")
    pedal_ratio: float = quantity("-", "pedal over quadrant ratio")
    cable_stiffness: float = quantity("N/mm", "cable, sheath and mounts")
    cable_damping: float = quantity("N s/m", "cable friction as viscous", sign=NON_NEGATIVE)
    lever_ratio: float = quantity("-", "release-fork ratio")
    bearing_mass: float = quantity("kg", "release bearing with lever and cable referred to it")
    bearing_preload: float = quantity("N", "self-adjuster preload on the fingers",
                                      sign=NON_NEGATIVE)
    finger_ratio: float = quantity("-", "diaphragm finger lever ratio")
    finger_stiffness: float = quantity("N/mm", "finger bending stiffness at the tip")
    diaphragm_thickness: float = quantity("mm", "diaphragm spring thickness t")
    diaphragm_cone_height: float = quantity("mm", "diaphragm cone height h")
    diaphragm_installed_deflection: float = quantity("mm", "installed deflection")
    clamp_load_nominal: float = quantity("N", "clamp load of the engaged clutch")
    plate_mass: float = quantity("kg", "pressure plate mass")
    strap_stiffness: float = quantity("N/mm", "drive straps, axial")
    strap_free_lift: float = quantity("mm", "plate lift at which the straps are unloaded",
                                      sign=NON_NEGATIVE)
    strap_angle: float = quantity("deg", "inclination of the drive straps", sign=NON_NEGATIVE,
                                  within=(0.0, math.pi / 2.0, False))
    strap_radius: float = quantity("m", "radius of the drive straps")
    strap_torque_sign: float = quantity("-", "+1: drive torque puts the straps in tension",
                                        sign=ANY_SIGN, within=(-1.0, 1.0, True))
    cover_stiffness: float = quantity("N/mm", "cover, axial")
    cover_mass: float = quantity("kg", "cover mass, axial")
    cover_damping: float = quantity("N s/m", "cover, axial", sign=NON_NEGATIVE)
    cushion_damping: float = quantity("N s/m", "cushion segments' internal friction",
                                      sign=NON_NEGATIVE)
    bearing_damping: float = quantity("N s/m", "release bearing", sign=NON_NEGATIVE)
    cushion_solid_stiffness: float = quantity("N/mm", "facings once the cushion is flat")
    cushion_compression: tuple[float, ...] = table("mm", "cushion curve: compression")
    cushion_force: tuple[float, ...] = table("N", "cushion curve: load at that compression")


@dataclass(frozen=True)
class EngineCharacteristics:
    """``[engine]``: an all-speed governed diesel, its full-load curve and its friction."""

    idle_speed: float = quantity("rpm", "governed idle speed")
    max_governed_speed: float = quantity("rpm", "governed speed at full accelerator")
    governor_gain: float = quantity("-", "proportional droop of the governor")
    governor_time_constant: float = quantity("s", "fuel-actuator lag")
    full_load_speed: tuple[float, ...] = table("rpm", "full-load curve: engine speed")
    full_load_torque: tuple[float, ...] = table("N m", "full-load curve: torque")
    friction_torque_idle: float = quantity("N m", "friction and pumping torque at idle",
                                           sign=NON_NEGATIVE)
    friction_torque_slope: float = quantity("N m/rpm", "growth of friction torque with speed",
                                            sign=NON_NEGATIVE)
    friction_speed: float = quantity("rpm", "speed of the tanh fade-in of friction")
    ripple_amplitude: float = quantity("N m", "firing torque ripple", sign=NON_NEGATIVE)
    cylinders: float = quantity("-", "cylinders of the four-stroke", whole=True)


@dataclass(frozen=True)
class Forcing:
    """``[forcing]``: geometric clamp-load modulation (model/forcing.py); each entry optional."""

    runout_tir: float = quantity("mm", "friction-face axial runout, peak to peak",
                                 sign=NON_NEGATIVE,
                                 absent=(0.0, "default: no face runout (forcing off)"))
    runout_phase: float = quantity("deg", "runout phase at zero slip angle", sign=ANY_SIGN,
                                   absent=(0.0, "default"))
    engine_orders: tuple[float, ...] = table(
        "-", "engine orders of the flywheel wobble",
        absent=([1.0, 2.0], "default: orders 1 and 2 (4-cylinder firing)"))
    engine_order_tir: tuple[float, ...] = table(
        "mm", "flywheel face wobble per order, peak to peak",
        absent=([0.0, 0.0], "default: no flywheel wobble (forcing off)"))
    engine_order_phase: tuple[float, ...] = table("deg", "phase per order at zero crank angle",
                                                  absent=([0.0, 0.0], "default"))


# a lining from an arctic cold start to well past where organic facings fade [degC]
TEMPERATURE_RANGE = (-60.0, 600.0, True)


@dataclass(frozen=True)
class Thermal:
    """``[thermal]``: the clutch's conduction network (model/thermal.py), degC throughout."""

    initial_temperature: float = quantity("degC", "every node at the start", sign=ANY_SIGN,
                                          within=TEMPERATURE_RANGE)
    ambient_temperature: float = quantity("degC", "bell-housing air", sign=ANY_SIGN,
                                          within=TEMPERATURE_RANGE)
    flywheel_mass: float = quantity("kg", "flywheel")
    pressure_plate_mass: float = quantity("kg", "pressure plate")
    disc_mass: float = quantity("kg", "friction disc")
    iron_specific_heat: float = quantity("J/(kg K)", "cast iron")
    disc_specific_heat: float = quantity("J/(kg K)", "friction disc, mass-weighted")
    iron_density: float = quantity("kg/m^3", "cast iron")
    iron_conductivity: float = quantity("W/(m K)", "cast iron")
    lining_effusivity: float = quantity("W s^0.5/(m^2 K)", "sqrt(k rho c) of the facing")
    face_nodes: float = quantity("-", "conduction nodes per iron part", whole=True)
    face_node_growth: float = quantity("-", "ratio of successive node spacings from the face")
    flywheel_thickness: float = quantity("mm", "depth of the flywheel's friction ring")
    pressure_plate_thickness: float = quantity("mm", "depth of the pressure plate")
    flywheel_convection: float = quantity("W/K", "flywheel to ambient", sign=NON_NEGATIVE)
    pressure_plate_convection: float = quantity("W/K", "pressure plate to ambient",
                                                sign=NON_NEGATIVE)
    disc_convection: float = quantity("W/K", "friction disc to ambient", sign=NON_NEGATIVE)


@dataclass(frozen=True)
class Road:
    """``[road]``: tyre-road grip (model/tyre.py)."""

    friction_coefficient: float = quantity("-", "peak coefficient of road adhesion")


@dataclass(frozen=True)
class Tyre:
    """``[tyre]``: the driven tyres (model/tyre.py)."""

    driven_axle_load_share: float = quantity("-", "share of the weight on the driven axle",
                                             within=(0.0, 1.0, True))
    slip_stiffness: float = quantity("-", "longitudinal slip stiffness per unit load")


@dataclass(frozen=True)
class Brake:
    """``[brake]``: the hill-hold brake on the driven wheels (model/tyre.py)."""

    hold_torque: float = quantity("N m", "holding torque at the wheels")
    hold_speed: float = quantity("m/s", "speed of the tanh build-up of the brake torque")
    release_band: float = quantity("-", "release band, a share of the torque that holds")


def section(record: type, *, optional: bool = False):
    """A section of the vehicle file: its record type; ``optional``: a file written before
    it existed may leave it out (its entries then come from the packaged reference)."""
    return field(metadata={"record": record, "optional": optional})


@dataclass(frozen=True)
class VehicleParameters:
    """A vehicle's parameters in SI, one record per file section (attribute = section name)."""

    driveline: GearRatios = section(GearRatios)
    inertia: Inertias = section(Inertias)
    vehicle: VehicleBody = section(VehicleBody)
    stiffness: ShaftStiffnesses = section(ShaftStiffnesses)
    calibration: Calibration = section(Calibration)
    damping: Damping = section(Damping)
    lining: Lining = section(Lining)
    damper: Damper = section(Damper)
    actuation: Actuation = section(Actuation)
    engine: EngineCharacteristics = section(EngineCharacteristics)
    forcing: Forcing = section(Forcing, optional=True)
    thermal: Thermal = section(Thermal, optional=True)
    road: Road = section(Road, optional=True)
    tyre: Tyre = section(Tyre, optional=True)
    brake: Brake = section(Brake, optional=True)

    @property
    def wheel_radius_m(self) -> float:
        """Rolling radius implied by Table 1: J_vehicle = m r^2 [m]."""
        return math.sqrt(self.inertia.vehicle / self.vehicle.mass)

    @property
    def overall_ratio(self) -> float:
        """Gear ratio times final drive ratio, input shaft to wheels [-]."""
        return self.driveline.gear_ratio * self.driveline.final_drive_ratio


def sections() -> Iterator[tuple[str, dataclasses.Field]]:
    """(section name, its field of ``VehicleParameters``) in file order."""
    for sec in dataclasses.fields(VehicleParameters):
        yield sec.name, sec


def entries() -> Iterator[tuple[str, str, dataclasses.Field]]:
    """(section, name, the entry's field) of every parameter, in file order."""
    for name, sec in sections():
        for entry in dataclasses.fields(sec.metadata["record"]):
            yield name, entry.name, entry


def from_si(si: dict) -> VehicleParameters:
    """The records of SI values keyed ``"section.name"`` (the loader's checked values)."""
    return VehicleParameters(**{
        name: sec.metadata["record"](**{entry.name: si[f"{name}.{entry.name}"]
                                        for entry in dataclasses.fields(sec.metadata["record"])})
        for name, sec in sections()})


def parameter(parameters: VehicleParameters, key: str):
    """The value of the dotted ``key`` (``"actuation.clamp_load_nominal"``) [SI].

    The one dotted-key view of the records, for code that names a parameter by its file key
    (overrides, sources, tests); an unknown key is a ``KeyError``.
    """
    section_name, _, name = key.partition(".")
    record = getattr(parameters, section_name, None) if section_name in FIELD_NAMES else None
    if record is None or name not in FIELD_NAMES[section_name]:
        raise KeyError(key)
    return getattr(record, name)


# Each section's entry names, in file order.
FIELD_NAMES: dict[str, tuple[str, ...]] = {
    name: tuple(entry.name for entry in dataclasses.fields(sec.metadata["record"]))
    for name, sec in sections()}
