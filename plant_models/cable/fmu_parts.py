"""FMU parameters and C physics shared by the cable robots' plant levels.

C conventions are :mod:`plant_models.fmugen`'s (``P_name`` parameters). ``CABLE_C`` defines,
when the FMU has the parameters:

- ``cable_elastic_tension(p, L, Ld, lam, lamd)``: the elastic unilateral cable, t = max(0,
  K(L − λ) + D(L̇ − λ̇)) while the cable is stretched (L > λ), else 0; K = EA/λ,
  D = damping_time·K (needs ``axial_stiffness``, ``damping_time``);
- ``cable_elastic_dtdv(p, lam, t)``: ∂t/∂L̇ of that tension (D while it pulls, else 0);
- ``cable_motor_acceleration(p, tm, t, vel)``: θ̈_m = (sat(τ_m) − B_m θ̇_m − k_t t)/J_m with
  k_t = r_d/n and sat at ±motor_torque_max (needs the drive parameters).
"""

from __future__ import annotations

from collections.abc import Sequence

from plant_models.fmugen import Variable

from .parameters import Drive, ElasticCable


def drive_parameters(drive: Drive) -> list[Variable]:
    """FMU parameters of the drums, gears and motors (start values from the robot file)."""
    return [
        Variable("drum_radius", "parameter", "fixed", "m", drive.drum_radius, "Drum radius r_d"),
        Variable("gear_ratio", "parameter", "fixed", "", drive.gear_ratio,
                 "Gear ratio n; payout rate = (r_d/n) * motor velocity"),
        Variable("motor_inertia", "parameter", "tunable", "kg.m2", drive.motor_inertia, "Motor + drum inertia J_m"),
        Variable("motor_damping", "parameter", "tunable", "N.m.s/rad", drive.motor_damping, "Motor viscous damping B_m"),
        Variable("motor_torque_max", "parameter", "tunable", "N.m", drive.motor_torque_max,
                 "Motor torque saturation |tau_m| <= max"),
    ]


def elastic_cable_parameters(cable: ElasticCable, t_min: float | Sequence[float]) -> list[Variable]:
    """FMU parameters of the elastic cables, with the pretension t_min held at the initial pose:
    one value for every cable (the C reads ``P_t_min``), or a sequence, one per cable (an array
    parameter ``t_min[1..n]``, read as ``P_t_min(i)``)."""
    per_cable = not isinstance(t_min, (int, float))
    return [
        Variable("axial_stiffness", "parameter", "tunable", "N", cable.axial_stiffness,
                 "EA; cable stiffness K = EA / free length"),
        Variable("damping_time", "parameter", "tunable", "s", cable.damping_time, "Cable damping D = damping_time * K"),
        Variable("t_min", "parameter", "fixed", "N", [float(v) for v in t_min] if per_cable else t_min,
                 "Pretension: each cable holds its t_min at the initial pose q0" if per_cable
                 else "Pretension: every cable holds t_min at the initial pose q0",
                 size=len(t_min) if per_cable else 1),
    ]


def motor_torque_variable(n_cables: int) -> Variable:
    """The motor-torque input of a level with drives."""
    return Variable("motor_torque", "input", "continuous", "N.m", 0.0,
                    "Motor torques (saturated at +-motor_torque_max)", size=n_cables)


def motor_output_variables(n_cables: int) -> list[Variable]:
    """Measured motor angles and velocities."""
    return [
        Variable("motor_angle", "output", "continuous", "rad",
                 description="Motor angles (positive winds the cable in)", size=n_cables),
        Variable("motor_velocity", "output", "continuous", "rad/s", description="Motor velocities", size=n_cables),
    ]


#: C snippet of an initialisation with drives: refuse non-physical drive parameters
CHECK_DRIVE_C = """\
if (!(P_drum_radius > 0.0 && P_gear_ratio > 0.0)) PLANT_ERROR("drum_radius and gear_ratio must be > 0");
if (!(P_motor_inertia > 0.0)) PLANT_ERROR("motor_inertia must be > 0 (got %g)", P_motor_inertia);
"""

CABLE_C = r"""
#ifdef P_axial_stiffness
/* elastic unilateral cable: free length lam, stretch delta = L - lam, t = max(0, K delta + D ddelta)
   while taut (delta > 0), 0 when slack; K = EA / lam, D = damping_time K */
static double cable_elastic_tension(const double *p, double L, double Ld, double lam, double lamd)
{
    const double delta = L - lam;
    if (!(delta > 0.0)) return 0.0;
    const double K = P_axial_stiffness / lam;
    const double t = K * delta + P_damping_time * K * (Ld - lamd);
    return t > 0.0 ? t : 0.0;
}

/* dt/d(Ld) of cable_elastic_tension (damping D while the cable pulls, else 0) */
static double cable_elastic_dtdv(const double *p, double lam, double t)
{
    return t > 0.0 ? P_damping_time * P_axial_stiffness / lam : 0.0;
}
#endif /* P_axial_stiffness */

#ifdef P_motor_inertia
/* motor: J_m theta'' + B_m theta' + k_t t = sat(tau_m), k_t = r_d / n */
static double cable_motor_acceleration(const double *p, double tm, double t, double vel)
{
    const double kt = P_drum_radius / P_gear_ratio;
    if (tm > P_motor_torque_max) tm = P_motor_torque_max;
    if (tm < -P_motor_torque_max) tm = -P_motor_torque_max;
    return (tm - P_motor_damping * vel - kt * t) / P_motor_inertia;
}
#endif /* P_motor_inertia */
"""
