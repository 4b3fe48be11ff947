"""Thermal model of the clutch: each friction face's temperature in and between launches.

Nodes, temperatures in degC (``NODE_NAMES``, in state order):

    0 .. F-1      flywheel: node 0 on its friction face, node k at depth x_k, the last at
                  the back of the friction ring (it also holds the rest of the flywheel)
    F .. 2F-1     pressure plate, the same way (node F on its friction face)
    2F            the friction disc: both linings and their steel carrier

with F = ``FACE_NODES`` per iron part. Why conduction in depth. mu(v, T, p) needs the
temperature of the friction face, and over a ~1 s slip the heat reaches only a few
millimetres into the iron: the face rises as the semi-infinite solid's
``2 q sqrt(t / pi) / e`` (e = sqrt(k rho c), the effusivity), tens of kelvin where a node for
the whole part would see a few. A single lumped surface layer matches that rise at one
duration only, so each part is discretised in depth instead: a vertex-centred finite-volume
grid on the friction ring's thickness L, node 0 on the face (its own temperature is the
face temperature, no extrapolation), the spacings growing geometrically from the face,
``h_k = h_0 r^k`` with ``h_0 = L (r - 1) / (r^(F-1) - 1)``; each node holds the iron of half
of the spacings beside it (``rho c A h / 2``, A the lining annulus), the last also the
part's mass beyond the ring; neighbours exchange ``G = k A / h``. Under a constant flux the
face node follows the semi-infinite solution within ~3 % from 0.3 s on (F = 7, r = 1.6;
tests/validation/test_thermal.py), and between launches the heat relaxes into the part by
the same conduction. The lining is a poor conductor and takes only ~7 % of the heat
(below), so one disc node holds both linings.

Heat (``heat_inputs_w``): each face takes the slip power of its own friction torque,
``P_face = (n/2) mu_face F_n R (w_e - w_d)`` [W] (the two faces' sum is the integrand of the
friction-loss integral, so the energy balance closes exactly); at each face the iron takes
``gamma = e_m / (e_m + e_l)`` of it and the lining the rest (Blok's partition for two
semi-infinite bodies in sliding contact, e the thermal effusivities). Cooling: conduction
between neighbouring nodes, convection ``hA (T - T_ambient)`` from the back node of each part
and from the disc (the faces touch the lining). No conduction across the interface: while
the clutch slips the partition already says where the heat goes, and between launches the
clutch is open (the driver holds the pedal down, the initial state of every launch).

Face temperatures (``face_temperatures_c``): the iron face node of each part. Blok's
partition is the split that makes both bodies' surfaces equally hot, so the iron face is the
contact temperature of that face; the disc node is the lining's bulk, not its surface, and
does not enter. mu is read per face (driveline.clutch_coupling); ``interface_temperature_c``
is the hotter face. Every parameter is data: the ``[thermal]`` table of the vehicle file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from clutch_judder.model.parameters import Lining, Thermal

FACE_NODES = 7   # nodes per iron part: the state layout (the vehicle file's thermal.face_nodes)
PARTS = ("flywheel", "plate")
NODE_NAMES = tuple(f"{part}_{k}" for part in PARTS for k in range(FACE_NODES)) + ("disc",)
N_NODES = len(NODE_NAMES)
FLYWHEEL_FACE, PLATE_FACE, DISC = 0, FACE_NODES, 2 * FACE_NODES
FACES = (FLYWHEEL_FACE, PLATE_FACE)
# The conduction links in order: (node, its deeper neighbour) in each part.
LINKS = tuple((first + k, first + k + 1) for first in FACES for k in range(FACE_NODES - 1))
N_LINKS = len(LINKS)
# The nodes cooled by convection, in order: the back of each part and the disc (the faces
# touch the lining, the inner nodes are inside the iron). Structural: the solver's Jacobian
# pattern lets only these feed the heat lost to ambient.
CONVECTED = (FLYWHEEL_FACE + FACE_NODES - 1, PLATE_FACE + FACE_NODES - 1, DISC)


@dataclass(frozen=True)
class ThermalNetwork:
    """The network's parameters (SI, temperatures in degC).

    ``capacity_j_k``: heat capacity of each node [J/K]; ``conductance_w_k``: conduction of
    each of ``LINKS`` [W/K]; ``convection_w_k``: hA to ambient of each of ``CONVECTED`` [W/K];
    ``metal_share``: gamma, the iron's share of a face's heat [-]; ``ambient_c``,
    ``initial_c`` [degC].
    """

    capacity_j_k: tuple[float, ...]
    conductance_w_k: tuple[float, ...]
    convection_w_k: tuple[float, ...]
    metal_share: float
    ambient_c: float
    initial_c: float


def node_depths_m(thickness_m: float, growth: float, n: int = FACE_NODES) -> np.ndarray:
    """Depths of a part's n nodes below its face [m]: 0, then spacings growing by ``growth``
    from the face to ``thickness_m`` (``h_k = h_0 growth^k``; equal spacings at growth 1)."""
    if growth == 1.0:
        spacing = np.full(n - 1, thickness_m / (n - 1))
    else:
        first = thickness_m * (growth - 1.0) / (growth ** (n - 1) - 1.0)
        spacing = first * growth ** np.arange(n - 1)
    return np.concatenate(([0.0], np.cumsum(spacing)))


def ring_mass_kg(t: Thermal, lining: Lining, thickness_m: float) -> float:
    """Mass of a part's friction ring [kg]: iron density x lining area x ``thickness_m``
    (the iron the nodes resolve; the part's mass beyond it sits on its back node)."""
    return t.iron_density * lining.area_m2 * thickness_m


def part_nodes(t: Thermal, lining: Lining, thickness_m: float,
               mass_kg: float) -> tuple[list[float], list[float]]:
    """(capacity of each node [J/K], conductance of each link face -> back [W/K]) of one
    iron part ``thickness_m`` deep [m] and ``mass_kg`` heavy [kg] (flywheel or plate)."""
    area, c_iron = lining.area_m2, t.iron_specific_heat
    spacing = np.diff(node_depths_m(thickness_m, t.face_node_growth))
    half = np.zeros(FACE_NODES)
    half[:-1] += 0.5 * spacing
    half[1:] += 0.5 * spacing
    capacity = t.iron_density * c_iron * area * half
    capacity[-1] += (mass_kg - ring_mass_kg(t, lining, thickness_m)) * c_iron
    conductance = t.iron_conductivity * area / spacing
    return [float(c) for c in capacity], [float(g) for g in conductance]


def build_network(t: Thermal, lining: Lining) -> ThermalNetwork:
    """The network of a vehicle's ``[thermal]`` and ``[lining]`` records (the module doc)."""
    c_fw, g_fw = part_nodes(t, lining, t.flywheel_thickness, t.flywheel_mass)
    c_pp, g_pp = part_nodes(t, lining, t.pressure_plate_thickness, t.pressure_plate_mass)
    convection = (t.flywheel_convection, t.pressure_plate_convection,
                  t.disc_convection)   # CONVECTED order
    e_iron = math.sqrt(t.iron_conductivity * t.iron_density * t.iron_specific_heat)
    return ThermalNetwork(
        capacity_j_k=tuple(c_fw + c_pp + [t.disc_mass * t.disc_specific_heat]),
        conductance_w_k=tuple(g_fw + g_pp), convection_w_k=convection,
        metal_share=e_iron / (e_iron + t.lining_effusivity),
        ambient_c=t.ambient_temperature, initial_c=t.initial_temperature)


def initial_temperatures_c(net: ThermalNetwork) -> tuple[float, ...]:
    """Every node at ``thermal.initial_temperature`` [degC]."""
    return (net.initial_c,) * N_NODES


def heat_inputs_w(net: ThermalNetwork, flywheel_power_w: float,
                  plate_power_w: float) -> tuple[float, ...]:
    """Heat into each node [W] from each face's slip power [W]: gamma of it to that face's
    iron, the rest of both to the disc."""
    q = [0.0] * N_NODES
    q[FLYWHEEL_FACE] = flywheel_power_w * net.metal_share
    q[PLATE_FACE] = plate_power_w * net.metal_share
    q[DISC] = flywheel_power_w + plate_power_w - q[FLYWHEEL_FACE] - q[PLATE_FACE]
    return tuple(q)


def heat_flows_w(net: ThermalNetwork, temps_c, flywheel_power_w: float, plate_power_w: float):
    """(net heat flow into each node [W], heat lost to ambient [W]) at node temperatures."""
    q = list(heat_inputs_w(net, flywheel_power_w, plate_power_w))
    for (near, deep), g in zip(LINKS, net.conductance_w_k):
        flow = g * (temps_c[near] - temps_c[deep])
        q[near] -= flow
        q[deep] += flow
    lost = 0.0
    for i, ha in zip(CONVECTED, net.convection_w_k):
        out = ha * (temps_c[i] - net.ambient_c)
        q[i] -= out
        lost += out
    return q, lost


def derivatives(net: ThermalNetwork, temps_c, flywheel_power_w: float, plate_power_w: float):
    """(dT/dt of each node [K/s], heat lost to ambient [W]): the thermal rows of the RHS."""
    q, lost = heat_flows_w(net, temps_c, flywheel_power_w, plate_power_w)
    return [qi / c for qi, c in zip(q, net.capacity_j_k)], lost


def face_temperatures_c(temps_c):
    """(flywheel face, pressure-plate face) temperatures [degC]: the iron face nodes.

    Works on scalars and on arrays (``temps_c[i]`` the node i's value or samples)."""
    return temps_c[FLYWHEEL_FACE], temps_c[PLATE_FACE]


def interface_temperature_c(temps_c):
    """The hotter face's temperature [degC] (scalars or arrays, as ``face_temperatures_c``)."""
    flywheel, plate = face_temperatures_c(temps_c)
    return np.maximum(flywheel, plate)


def stored_heat_j(net: ThermalNetwork, temps_c, temps0_c) -> float:
    """Heat stored in the nodes relative to ``temps0_c`` [J]: sum C_i (T_i - T0_i)."""
    return float(sum(c * (t - t0) for c, t, t0 in zip(net.capacity_j_k, temps_c, temps0_c)))


def system_matrix(net: ThermalNetwork) -> np.ndarray:
    """A of the network at rest, dT/dt = A (T - T_ambient) [1/s] (no slip power)."""
    a = np.zeros((N_NODES, N_NODES))
    for j in range(N_NODES):
        unit = np.zeros(N_NODES)
        unit[j] = 1.0
        q, _lost = heat_flows_w(net, unit + net.ambient_c, 0.0, 0.0)
        a[:, j] = np.array(q) / np.array(net.capacity_j_k)
    return a


def after_rest(net: ThermalNetwork, temps_c, rest_s: float) -> tuple[float, ...]:
    """Node temperatures [degC] after ``rest_s`` [s] of rest (no slip), exactly.

    The network is linear at rest, so ``T(t) = T_a + expm(A t) (T(0) - T_a)``.
    """
    if rest_s < 0.0:
        raise ValueError(f"rest must not be negative, got {rest_s} s")
    excess = np.asarray(temps_c, dtype=float) - net.ambient_c
    return tuple(float(v) for v in net.ambient_c + expm(system_matrix(net) * rest_s) @ excess)
