"""Torsional damper between friction disc and hub (eq. 23, as intended).

theta [rad] is the disc angle minus the hub angle. The printed eq. 23 repeats k1+ in its last
stage and garbles the first; the intended characteristic (NOTES.md) is continuous, slope k1 up
to each knee and k2 beyond it:

    M =  k1+ theta                                   0 <= theta <= theta+
    M =  k1+ theta+ + k2+ (theta - theta+)           theta > theta+
    M =  k1- theta                                   -theta- <= theta < 0
    M = -k1- theta- + k2- (theta + theta-)           theta < -theta-

Hysteresis friction (eq. 23's "frictional torque") is added by the driveline as
``M_h tanh(d theta/dt / w_h)``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DamperCurve:
    """Two-stage damper: stiffnesses [N m/rad] and knee angles [rad] (both knees > 0)."""

    k1_pos: float
    k2_pos: float
    knee_pos: float
    k1_neg: float
    k2_neg: float
    knee_neg: float

    def torque(self, theta: float) -> float:
        """Spring torque [N m] transmitted from disc to hub at relative angle theta [rad]."""
        if theta >= 0.0:
            if theta <= self.knee_pos:
                return self.k1_pos * theta
            return self.k1_pos * self.knee_pos + self.k2_pos * (theta - self.knee_pos)
        if theta >= -self.knee_neg:
            return self.k1_neg * theta
        return -self.k1_neg * self.knee_neg + self.k2_neg * (theta + self.knee_neg)

    def stiffness(self, theta: float) -> float:
        """Local slope dM/dtheta [N m/rad]."""
        if theta >= 0.0:
            return self.k1_pos if theta <= self.knee_pos else self.k2_pos
        return self.k1_neg if theta >= -self.knee_neg else self.k2_neg

    def energy(self, theta: float) -> float:
        """Stored energy [J]: the integral of torque from 0 to theta."""
        if theta >= 0.0:
            k1, k2, knee, t = self.k1_pos, self.k2_pos, self.knee_pos, theta
        else:
            k1, k2, knee, t = self.k1_neg, self.k2_neg, self.knee_neg, -theta
        if t <= knee:
            return 0.5 * k1 * t * t
        return 0.5 * k1 * knee * knee + k1 * knee * (t - knee) + 0.5 * k2 * (t - knee) ** 2

    def angle_at(self, torque_nm: float) -> float:
        """Inverse of ``torque``: relative angle [rad] that carries ``torque_nm``."""
        if torque_nm >= 0.0:
            m1 = self.k1_pos * self.knee_pos
            return torque_nm / self.k1_pos if torque_nm <= m1 else \
                self.knee_pos + (torque_nm - m1) / self.k2_pos
        m1 = self.k1_neg * self.knee_neg
        return torque_nm / self.k1_neg if -torque_nm <= m1 else \
            -self.knee_neg + (torque_nm + m1) / self.k2_neg
