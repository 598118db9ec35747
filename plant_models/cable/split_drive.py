"""The drive unit of a split plant: motors and drums only, for any number of cables.

At the ``split`` fidelity a robot's plant is two FMUs the orchestrator couples: this drive
(inputs motor torques and the arm's drum-side cable tensions; outputs motor angles and
velocities and the cable payout) and the family's arm FMU (inputs the payout; outputs the
tensions). :data:`SPLIT_COUPLINGS` are the signals that cross between the two.
"""

from __future__ import annotations

from plant_models.family import fmu_model_name
from plant_models.fmugen import PlantDefinition, State, Variable

from .fmu_parts import CABLE_C, CHECK_DRIVE_C, drive_parameters, motor_output_variables, motor_torque_variable
from .parameters import Drive

#: (from FMU role, output, to FMU role, input) of a split plant's internal coupling
SPLIT_COUPLINGS = (
    ("drive", "cable_payout", "arm", "cable_payout"),
    ("drive", "cable_payout_velocity", "arm", "cable_payout_velocity"),
    ("arm", "cable_tension", "drive", "cable_tension"),
)

_DERIVATIVES = """\
for (int c = 0; c < NC; ++c) {
    double tm = U_motor_torque(c), t = U_cable_tension(c);
    if (!isfinite(tm) || !isfinite(t)) PLANT_ERROR("input of cable %d is not finite", c + 1);
    if (t < 0.0) t = 0.0;
    DX_motor_angle_state(c) = X_motor_velocity_state(c);
    DX_motor_velocity_state(c) = cable_motor_acceleration(p, tm, t, X_motor_velocity_state(c));
}
"""

_OUTPUTS = """\
const double kt = P_drum_radius / P_gear_ratio;
for (int c = 0; c < NC; ++c) {
    Y_motor_angle(c) = X_motor_angle_state(c);
    Y_motor_velocity(c) = X_motor_velocity_state(c);
    Y_cable_payout(c) = -kt * X_motor_angle_state(c);
    Y_cable_payout_velocity(c) = -kt * X_motor_velocity_state(c);
}
"""


def split_drive(name: str, robot_label: str, n_cables: int, drive: Drive, internal_step: float) -> PlantDefinition:
    """The drive FMU ``name`` of a robot with ``n_cables`` cables; RK4 at ``internal_step`` s
    (the drive alone is first order in velocity, pole −B_m/J_m)."""
    variables = drive_parameters(drive) + [
        motor_torque_variable(n_cables),
        Variable("cable_tension", "input", "continuous", "N", 0.0, "Drum-side cable tensions (from the arm FMU)",
                 size=n_cables),
        *motor_output_variables(n_cables),
        Variable("cable_payout", "output", "continuous", "m",
                 description="Cable paid out by the drum since the start, -(r_d/n) theta_m", size=n_cables),
        Variable("cable_payout_velocity", "output", "continuous", "m/s", description="d(cable_payout)/dt",
                 size=n_cables),
    ]
    states = (State("motor_angle_state", n_cables, "rad", 0.0, "Motor angle"),
              State("motor_velocity_state", n_cables, "rad/s", 0.0, "Motor velocity"))
    return PlantDefinition(
        name=name,
        description=(f"{robot_label} split level, drive unit: motors and drums, J_m theta'' + B_m theta' + (r_d/n) t "
                     f"= sat(tau_m); internal step {internal_step:g} s (RK4; the drive alone is first order in "
                     "velocity, pole -B_m/J_m)"),
        variables=tuple(variables),
        states=states,
        helpers_c=f"#define NC {n_cables}\n" + CABLE_C,
        initialize_c=CHECK_DRIVE_C,
        derivatives_c=_DERIVATIVES,
        outputs_c=_OUTPUTS,
        internal_step=internal_step,
        integrator="rk4",
        default_step=1e-3,
        stop_time=1.0,
        author="cdrm-cosim plant_models.cable",
    )


def split_pair(robot_name: str, label: str, n_cables: int, drive: Drive, internal_step: float,
               arm: PlantDefinition) -> dict[str, PlantDefinition]:
    """A ``split`` level's FMUs by role: the shared drive (``ROBOT_split_drive``), then the
    family's ``arm`` — the roles :data:`SPLIT_COUPLINGS` names."""
    return {"drive": split_drive(fmu_model_name(robot_name, "split-drive"), label, n_cables, drive, internal_step),
            "arm": arm}
