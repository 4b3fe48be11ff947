"""The actuation chain: pedal to clamp load, as three dynamic axial degrees of freedom.

Route (Section 3, Table 2): the prescribed pedal travel moves the cable's pedal end through the
quadrant; the cable (compliant) pulls the release lever, which pushes the release bearing
(mass ``m_b``, lever and cable referred to it) onto the diaphragm-spring fingers (compliant).
The diaphragm spring, massless, pivots on the cover (axial mass and stiffness) and presses the
pressure plate (mass ``m_p``, pulled back by the drive straps) onto the cushion spring, whose
force is the clamp load F_n on the disc.

Coordinates [m]: bearing stroke ``y_b`` (towards the flywheel, releasing), plate lift ``x_p``
(away from the flywheel; 0 where the lining touches the uncompressed cushion, negative while
the cushion is compressed), cover deflection ``x_c`` (away from the flywheel). Diaphragm
deflection from its free cone is ``s = s_inst + (x_p - x_p_inst) - (x_c - x_c_inst)``.

Diaphragm force: Almen-Laszlo for a Belleville spring, ``P ~ s [(h - s)(h - s/2) t + t^3]``,
scaled so that with the pedal released and no torque the clamp load is the nominal one.
Moment balance of the massless spring about its pivot gives the plate force
``F_pp = P(s) - i_f F_b`` with finger ratio ``i_f`` and bearing force ``F_b``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from clutch_judder.model.parameters import Actuation
from clutch_judder.model.tables import Table

COVER_FIXED_POINT_STEPS = 8   # the cover is ~50x stiffer than the rest: converges to rounding


def almen_laszlo_shape(s_m: float, cone_height_m: float, thickness_m: float) -> float:
    """Almen-Laszlo load of a Belleville spring without its constant factor [m^4].

    ``s [(h - s)(h - s/2) t + t^3]`` for deflection s from the free cone, free cone height h
    and thickness t; the geometric constant (diameters, E, nu) multiplies it and is set here by
    the nominal clamp load instead (``AxialChain.p_scale``).
    """
    h, t = cone_height_m, thickness_m
    return s_m * ((h - s_m) * (h - 0.5 * s_m) * t + t**3)


@dataclass(frozen=True)
class AxialChain:
    """Compiled parameters of the actuation chain (SI units throughout)."""

    stroke_m: float           # rigid bearing stroke at full pedal
    k_cable: float            # cable stiffness referred to the bearing [N/m]
    c_cable: float            # cable damping referred to the bearing [N s/m]
    m_b: float
    c_b: float
    preload_n: float
    i_f: float
    k_f: float
    h: float
    t: float
    s_inst: float
    p_scale: float            # [N/m^4] factor on almen_laszlo_shape
    m_p: float
    k_s: float
    x_strap_free: float
    strap_gain: float         # axial plate force per N m of friction torque [1/m]
    m_c: float
    k_c: float
    c_c: float
    c_cush: float
    k_cush_nom: float
    k_solid: float
    cushion: Table
    c_max: float              # last compression of the cushion table [m]
    f_max: float
    x_p_inst: float
    x_c_inst: float
    clamp_nominal_n: float

    def cushion_force(self, x_p: float) -> tuple[float, float]:
        """Cushion force [N] and stiffness [N/m] at plate lift x_p (compression -x_p)."""
        c = -x_p
        if c <= 0.0:
            return 0.0, 0.0
        if c >= self.c_max:
            return self.f_max + self.k_solid * (c - self.c_max), self.k_solid
        return self.cushion.value(c), self.cushion.slope(c)

    def deflection(self, x_p: float, x_c: float) -> float:
        """Diaphragm deflection s from its free cone [m]."""
        return self.s_inst + (x_p - self.x_p_inst) - (x_c - self.x_c_inst)

    def clamp_load(self, x_p: float, v_p: float) -> float:
        """Clamp load F_n [N]: the cushion's spring force plus its damping, never negative."""
        f_cush, k_cush = self.cushion_force(x_p)
        clamp = f_cush - self.c_cush * (k_cush / self.k_cush_nom) * v_p
        return clamp if clamp > 0.0 else 0.0

    def accelerations(self, y_cmd, v_cmd, y_b, v_b, x_p, x_c, v_c, clamp_n, torque_nm):
        """Accelerations of bearing, plate and cover [m/s^2].

        ``y_cmd``/``v_cmd``: rigid bearing stroke commanded by the pedal and its rate;
        ``clamp_n``: the clamp load from ``clamp_load``; ``torque_nm``: friction torque
        through the clutch, which the inclined straps turn into an axial plate force.
        """
        f_cable = self.k_cable * (y_cmd - y_b) + self.c_cable * (v_cmd - v_b)
        f_cable = (f_cable if f_cable > 0.0 else 0.0) + self.preload_n
        s = self.deflection(x_p, x_c)
        y_tip = self.i_f * (s - self.s_inst) - (x_c - self.x_c_inst)
        f_b = self.k_f * (y_b - y_tip)
        if f_b < 0.0:
            f_b = 0.0
        f_pp = self.p_scale * almen_laszlo_shape(s, self.h, self.t) - self.i_f * f_b
        # straps pull the plate back (+x); the plate face passes half the friction torque to
        # the cover through them, and their inclination turns that into an axial force
        f_strap = self.k_s * (self.x_strap_free - x_p) + self.strap_gain * 0.5 * torque_nm
        a_b = (f_cable - f_b - self.c_b * v_b) / self.m_b
        a_p = (clamp_n - f_pp + f_strap) / self.m_p
        a_c = (f_pp - f_b - self.k_c * x_c - self.c_c * v_c) / self.m_c
        return a_b, a_p, a_c

    def static_state(self, y_cmd: float, torque_nm: float = 0.0) -> np.ndarray:
        """Equilibrium (y_b, x_p, x_c) [m] for a held pedal command (bearing stroke y_cmd).

        Reduced to one unknown, the plate lift, and bracketed: for a trial lift the plate
        balance fixes the spring force on the plate, the (very stiff) cover follows by fixed
        point, the moment balance gives the bearing force that this needs, and the residual
        is the cable force available at the bearing position that the fingers then have,
        minus that bearing force. The chain's net stiffness is positive, so the residual falls
        monotonically with lift and Brent's method cannot miss the root across the contact
        kinks (cable slack, finger contact, cushion contact) that defeat a 3-D Newton solve.
        """
        def state_at(x_p):
            clamp, _ = self.cushion_force(x_p)
            f_pp = clamp + self.k_s * (self.x_strap_free - x_p) \
                + self.strap_gain * 0.5 * torque_nm
            x_c = self.x_c_inst
            for _ in range(COVER_FIXED_POINT_STEPS):
                s = self.deflection(x_p, x_c)
                f_b = (self.p_scale * almen_laszlo_shape(s, self.h, self.t) - f_pp) / self.i_f
                x_c = (f_pp - f_b) / self.k_c
            y_tip = self.i_f * (self.deflection(x_p, x_c) - self.s_inst) - (x_c - self.x_c_inst)
            y_b = y_tip + max(f_b, 0.0) / self.k_f
            f_cable = max(self.k_cable * (y_cmd - y_b), 0.0) + self.preload_n
            return f_cable - f_b, y_b, x_c

        lo, hi = -(self.c_max + self.f_max / self.k_solid), self.x_strap_free
        x_p = brentq(lambda x: state_at(x)[0], lo, hi, xtol=1e-15, rtol=1e-14, maxiter=200)
        _, y_b, x_c = state_at(x_p)
        return np.array([y_b, x_p, x_c])


def build_axial_chain(a: Actuation) -> AxialChain:
    """Compile a vehicle's actuation record ``a`` (SI) into the chain the RHS evaluates."""
    cushion = Table(a.cushion_compression, a.cushion_force)
    nominal = a.clamp_load_nominal
    c_nom = brentq(lambda c: cushion.value(c) - nominal, 0.0, a.cushion_compression[-1])
    x_p_inst = -c_nom
    f_strap_inst = a.strap_stiffness * (a.strap_free_lift - x_p_inst)
    preload = a.bearing_preload
    f_pp_inst = nominal + f_strap_inst  # plate balance: spring = clamp + strap pull-back
    h, t, s_inst = a.diaphragm_cone_height, a.diaphragm_thickness, \
        a.diaphragm_installed_deflection
    p_scale = (f_pp_inst + a.finger_ratio * preload) / almen_laszlo_shape(s_inst, h, t)
    lever = a.lever_ratio
    return AxialChain(
        stroke_m=a.pedal_travel / (a.pedal_ratio * lever),
        k_cable=a.cable_stiffness * lever**2, c_cable=a.cable_damping * lever**2,
        m_b=a.bearing_mass, c_b=a.bearing_damping, preload_n=preload,
        i_f=a.finger_ratio, k_f=a.finger_stiffness, h=h, t=t, s_inst=s_inst,
        p_scale=p_scale, m_p=a.plate_mass, k_s=a.strap_stiffness,
        x_strap_free=a.strap_free_lift,
        strap_gain=a.strap_torque_sign * math.tan(a.strap_angle) / a.strap_radius,
        m_c=a.cover_mass, k_c=a.cover_stiffness, c_c=a.cover_damping,
        c_cush=a.cushion_damping, k_cush_nom=cushion.slope(c_nom),
        k_solid=a.cushion_solid_stiffness, cushion=cushion,
        c_max=a.cushion_compression[-1], f_max=a.cushion_force[-1],
        x_p_inst=x_p_inst, x_c_inst=(f_pp_inst - preload) / a.cover_stiffness,
        clamp_nominal_n=nominal,
    )
