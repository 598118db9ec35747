"""Robot-file tables every cable robot has: ``[tension]``, ``[drive]``, ``[cable]`` (SI units).

The meaning and sign rules are in ``docs/cable_layer.md``: a drum of radius r_d on a motor
through a gear ratio n pays a cable out at −(r_d/n)·θ̇_m (θ_m > 0 winds in); the motor obeys
J_m θ̈_m + B_m θ̇_m + (r_d/n)·t = sat(τ_m); an elastic cable of free length λ pulls with
t = max(0, K(L − λ) + D(L̇ − λ̇)), K = EA/λ, D = damping_time·K.
"""

from __future__ import annotations

from dataclasses import dataclass

from plant_models.datafiles import checked, non_negative, positive


@dataclass(frozen=True)
class Tension:
    """Cable tension bounds of the allocation (N): t_min keeps every cable taut."""

    t_min: float = checked(non_negative)
    t_max: float = checked(positive)


@dataclass(frozen=True)
class Drive:
    """Drum radius r_d (m), gear ratio n (-), motor + drum inertia J_m (kg·m²), motor viscous
    damping B_m (N·m·s/rad), motor torque limit (N·m)."""

    drum_radius: float = checked(positive)
    gear_ratio: float = checked(positive)
    motor_inertia: float = checked(positive)
    motor_damping: float = checked(non_negative)
    motor_torque_max: float = checked(positive)

    @property
    def cable_per_motor_angle(self) -> float:
        """k_t = r_d / n (m/rad): cable wound in per motor radian, and tension-to-torque gain."""
        return self.drum_radius / self.gear_ratio


@dataclass(frozen=True)
class ElasticCable:
    """Elastic cable: axial stiffness EA (N); damping D = damping_time · K (s)."""

    axial_stiffness: float = checked(positive)
    damping_time: float = checked(non_negative)
