"""fmugen plant definitions of a generic CDPR at its fidelity levels (``docs/families/cdpr.md``,
"Plant"), generated from its robot file.

Every robot parameter becomes an FMU parameter whose start value comes from the robot file
(the exit points, attachments and pulley axes as 3 values per cable, cable by cable); the C
physics lives in :mod:`plant_models.families.cdpr.physics_c`, the drive and elastic cable in
:mod:`plant_models.cable`. The levels are assembled in :mod:`plant_models.families.cdpr`.

Output names are the same at every level: ``pose`` and ``velocity`` (the controller's q and
q̇: planar (x, y, φ); spatial (P, θ) and (v_P, θ̇); translational P and v_P),
``cable_length``, ``cable_velocity``, ``cable_tension``, ``cable_wrench`` (the generalised
force of the cables, A t: planar (F_x, F_y, M_z); spatial (F, T(θ)ᵀ M_P); translational (F,
M_P), about P, world) and, for the 6-DOF plants (spatial, translational), ``position`` (P),
``orientation`` (rotation vector), ``tilt`` and ``angular_velocity`` (world); with drives
``motor_angle``, ``motor_velocity`` and ``drive_tension`` (the sum of each drive's cables).
"""

from __future__ import annotations

from plant_models.cable.fmu_parts import (
    CHECK_DRIVE_C,
    drive_parameters,
    elastic_cable_parameters,
    motor_output_variables,
    motor_torque_variable,
)
from plant_models.family import rk4_plant
from plant_models.fmugen import PlantDefinition, State, Variable

from .parameters import CdprParameters
from .physics_c import helpers_c

AUTHOR = "cdrm-cosim plant_models.families.cdpr"

#: (from role, output, to role, input) of the split level: one payout per drive, the drive's
#: load the sum of its cables' tensions
CDPR_SPLIT_COUPLINGS = (
    ("drive", "cable_payout", "arm", "drive_payout"),
    ("drive", "cable_payout_velocity", "arm", "drive_payout_velocity"),
    ("arm", "drive_tension", "drive", "cable_tension"),
)


def _flat(points) -> list[float]:
    return [float(v) for row in points for v in row]


def _planar(params: CdprParameters) -> bool:
    return params.platform.motion == "planar"


def _units(params: CdprParameters) -> tuple[str, str, str]:
    """Units of pose, velocity and generalised force."""
    return {"planar": ("m,m,rad", "m/s,m/s,rad/s", "N,N,N.m"),
            "spatial": ("m,m,m,rad,rad,rad", "m/s,m/s,m/s,rad/s,rad/s,rad/s", "N,N,N,N.m,N.m,N.m"),
            "translational": ("m,m,m", "m/s,m/s,m/s", "N,N,N,N.m,N.m,N.m")}[params.platform.motion]


def _platform_parameters(params: CdprParameters) -> list[Variable]:
    nc, planar = params.n_cables, _planar(params)
    n0 = 3 if planar else 6
    x0 = list(params.home_pose()) + ([0.0] * 3 if params.platform.motion == "translational" else [])
    inertia = (Variable("inertia_z", "parameter", "tunable", "kg.m2", params.platform.inertia[0],
                        "Moment of inertia I_zz about the centre of mass") if planar else
               Variable("inertia", "parameter", "tunable", "kg.m2", list(params.platform.inertia),
                        "Inertia tensor about the centre of mass, platform axes: I_xx, I_yy, I_zz, I_xy, I_xz, I_yz",
                        size=6))
    return [
        Variable("exits", "parameter", "fixed", "m", _flat(params.exits()),
                 "Exit point D_i of cable i (world): elements 3i+1..3i+3 are (x, y, z)", size=3 * nc),
        Variable("attachments", "parameter", "fixed", "m", _flat(params.attachments()),
                 "Attachment b_i of cable i (platform frame, from P): elements 3i+1..3i+3", size=3 * nc),
        Variable("pulley_axes", "parameter", "fixed", "", _flat(params.pulley_axes()),
                 "Unit swivel axis a_i of cable i's pulley (world; 0 for an eyelet): elements 3i+1..3i+3",
                 size=3 * nc),
        Variable("pulley_radii", "parameter", "fixed", "m", list(params.pulley_radii()),
                 "Pulley radius r_i of cable i (0: an eyelet at D_i)", size=nc),
        Variable("gravity_vector", "parameter", "tunable", "m/s2", list(params.platform.gravity_vector_3d()),
                 "Gravity acceleration acting on the motion (world)", size=3),
        Variable("mass", "parameter", "tunable", "kg", params.platform.mass, "Platform mass m"),
        Variable("centre_of_mass", "parameter", "fixed", "m", list(params.centre_of_mass()),
                 "r_g: centre of mass from P, platform frame", size=3),
        inertia,
        Variable("x0", "parameter", "fixed", "m,m,rad" if planar else "m,m,m,rad,rad,rad", x0,
                 "Initial pose: (x, y, phi)" if planar else "Initial pose: P (m) and the rotation vector (rad)",
                 size=n0),
        Variable("v0", "parameter", "fixed", "m/s,m/s,rad/s" if planar else "m/s,m/s,m/s,rad/s,rad/s,rad/s",
                 [0.0] * n0, "Initial velocity: (v_x, v_y, phi')" if planar
                 else "Initial velocity of P (m/s) and angular velocity (rad/s, world)", size=n0),
    ]


def _outputs(params: CdprParameters, tension_feedthrough, wrench_feedthrough) -> list[Variable]:
    nc, nq, nw = params.n_cables, params.n_dof, params.n_wrench
    pose_unit, velocity_unit, force_unit = _units(params)
    out = [
        Variable("pose", "output", "continuous", pose_unit, description="Pose q (the controller's coordinates)",
                 size=nq),
        Variable("velocity", "output", "continuous", velocity_unit, description="dq/dt", size=nq),
        Variable("cable_length", "output", "continuous", "m",
                 description="L_i from the exit D_i to the attachment (a pulley's wrap included)", size=nc),
        Variable("cable_velocity", "output", "continuous", "m/s", description="dL_i/dt (positive: paying out)",
                 size=nc),
        Variable("cable_tension", "output", "continuous", "N",
                 description="Tension at the attachment points, >= 0, exactly 0 when slack", size=nc,
                 feedthrough=tension_feedthrough),
        Variable("cable_wrench", "output", "continuous", force_unit,
                 description="Generalised force of the cables A t (about P, world)", size=nw,
                 feedthrough=wrench_feedthrough),
    ]
    if not _planar(params):
        out += [
            Variable("position", "output", "continuous", "m", description="P, the platform's reference point",
                     size=3),
            Variable("orientation", "output", "continuous", "rad",
                     description="Rotation vector (axis * angle) of the platform", size=3),
            Variable("tilt", "output", "continuous", "rad", description="Angle between the platform z axis and z"),
            Variable("angular_velocity", "output", "continuous", "rad/s", description="Angular velocity (world)",
                     size=3),
        ]
    return out


def _disturbance(params: CdprParameters) -> list[Variable]:
    if _planar(params):
        return []
    return [Variable("disturbance", "input", "continuous", "N", 0.0,
                     "Disturbance force at the centre of mass (world frame)", size=3)]


def _platform_states(params: CdprParameters) -> list[State]:
    planar = _planar(params)
    return [State("com_position", 3, "m", 0.0, "Centre of mass r_c (world)"),
            State("com_velocity", 3, "m/s", 0.0, "Velocity of the centre of mass (world)"),
            State("attitude", 1, "rad", 0.0, "Angle phi") if planar else
            State("attitude", 4, "", [1.0, 0.0, 0.0, 0.0],
                  "Quaternion (w, x, y, z), platform to world; normalised wherever it is read"),
            State("angular_velocity_state", 1 if planar else 3, "rad/s", 0.0,
                  "phi'" if planar else "Angular velocity in the platform frame")]


def _free_length_state(params: CdprParameters) -> State:
    return State("cable_free_length0", params.n_cables, "m", 1.0,
                 "Free cable length lambda0 at zero payout, set at initialisation for pretension t_min")


def _check_inertia(params: CdprParameters) -> str:
    if _planar(params):
        return ('if (!(P_mass > 0.0)) PLANT_ERROR("mass must be > 0 (got %g)", P_mass);\n'
                'if (!(P_inertia_z > 0.0)) PLANT_ERROR("inertia_z must be > 0 (got %g)", P_inertia_z);\n')
    return """\
if (!(P_mass > 0.0)) PLANT_ERROR("mass must be > 0 (got %g)", P_mass);
{   /* positive definite: the leading minors (Sylvester) */
    const double xx = P_inertia(0), yy = P_inertia(1), zz = P_inertia(2), xy = P_inertia(3), xz = P_inertia(4),
                 yz = P_inertia(5);
    const double m2 = xx * yy - xy * xy, m3 = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
    if (!(xx > 0.0 && m2 > 0.0 && m3 > 0.0)) PLANT_ERROR("inertia tensor must be positive definite");
}
"""


# level start: r_c = P0 + R r_g, v_c = v_P0 + w0 x R r_g, attitude from x0, w_b = R^T w0
_INIT_PLANAR = """\
if (!cd_all_finite(P_x0_PTR, 3) || !cd_all_finite(P_v0_PTR, 3)) PLANT_ERROR("x0 and v0 must be finite");
{
    const double cp = cos(P_x0(2)), sp = sin(P_x0(2));
    const double c0 = cp * P_centre_of_mass(0) - sp * P_centre_of_mass(1), c1 = sp * P_centre_of_mass(0) + cp * P_centre_of_mass(1);
    X_com_position(0) = P_x0(0) + c0; X_com_position(1) = P_x0(1) + c1; X_com_position(2) = 0.0;
    X_com_velocity(0) = P_v0(0) - P_v0(2) * c1; X_com_velocity(1) = P_v0(1) + P_v0(2) * c0; X_com_velocity(2) = 0.0;
    X_attitude = P_x0(2);
    X_angular_velocity_state = P_v0(2);
}
"""

_INIT_SPATIAL = """\
if (!cd_all_finite(P_x0_PTR, 6) || !cd_all_finite(P_v0_PTR, 6)) PLANT_ERROR("x0 and v0 must be finite");
{
    cd_state_t s;
    double q[4];
    const double zero[3] = {0.0, 0.0, 0.0};
    cd_quaternion(P_x0_PTR + 3, q);
    if (cd_frame(p, zero, zero, q, zero, &s)) PLANT_ERROR("x0: degenerate rotation");
    const double *w = P_v0_PTR + 3;
    for (int a = 0; a < 3; ++a) {
        X_com_position(a) = P_x0(a) + s.c[a];
        X_attitude(a) = q[a];
        X_angular_velocity_state(a) = s.R[0][a] * w[0] + s.R[1][a] * w[1] + s.R[2][a] * w[2];
    }
    X_attitude(3) = q[3];
    X_com_velocity(0) = P_v0(0) + w[1] * s.c[2] - w[2] * s.c[1];
    X_com_velocity(1) = P_v0(1) + w[2] * s.c[0] - w[0] * s.c[2];
    X_com_velocity(2) = P_v0(2) + w[0] * s.c[1] - w[1] * s.c[0];
}
"""

_FRAME = """\
cd_state_t s;
if (cd_frame(p, X_com_position_PTR, X_com_velocity_PTR, X_ATT, X_OMEGA, &s))
    PLANT_ERROR("attitude quaternion is degenerate");
"""

_CABLES = """\
{
    const int bad = cd_cables(p, TIN, LAM, LAMD, &s);
    if (bad) PLANT_ERROR("cable %d has no length (its attachment is at its exit or inside its pulley)", bad);
}
"""


def _cables(tin: str, lam: str, lamd: str) -> str:
    return _CABLES.replace("TIN", tin).replace("LAMD", lamd).replace("LAM", lam)


_INIT_FREE_LENGTH = """\
if (!(P_axial_stiffness > 0.0)) PLANT_ERROR("axial_stiffness must be > 0 (got %g)", P_axial_stiffness);
for (int i = 0; i < NC; ++i)
    if (!(P_t_min(i) >= 0.0)) PLANT_ERROR("t_min[%d] must be >= 0 (got %g)", i + 1, P_t_min(i));
{
    const double tin[NC] = {0.0};
""" + _FRAME.replace("\n", "\n    ").rstrip(" ") + """\
    const int bad = cd_cables(p, tin, NULL, NULL, &s);
    if (bad) PLANT_ERROR("cable %d has no length at x0 (its attachment is at its exit or inside its pulley)", bad);
    /* each cable's own t_min: t_min_i = (EA / lam0_i) (L_i(x0) - lam0_i)  ->  lam0_i = EA L_i / (EA + t_min_i) */
    for (int i = 0; i < NC; ++i)
        X_cable_free_length0(i) = P_axial_stiffness * s.L[i] / (P_axial_stiffness + P_t_min(i));
}
"""


def _applied(params: CdprParameters, wrench: bool) -> str:
    """C: the applied force fa (at P) and moment ma (about P) of the wrench input or the disturbance."""
    motion = params.platform.motion
    code = "double fa[3] = {0.0, 0.0, 0.0}, ma[3] = {0.0, 0.0, 0.0};\n"
    if wrench:
        n = params.n_wrench
        code += f"""\
double wq[{n}];
for (int k = 0; k < {n}; ++k) {{
    if (!isfinite(U_wrench(k))) PLANT_ERROR("wrench[%d] is not finite", k + 1);
    wq[k] = U_wrench(k);
}}
"""
        code += {"planar": "fa[0] = wq[0]; fa[1] = wq[1]; ma[2] = wq[2];\n",
                 "translational": "for (int a = 0; a < 3; ++a) { fa[a] = wq[a]; ma[a] = wq[3 + a]; }\n",
                 "spatial": "for (int a = 0; a < 3; ++a) fa[a] = wq[a];\n"
                            "{ double th[3]; cd_rotation_vector(s.q, th); cd_rotation_jacobian(th, wq + 3, -1, ma); }\n",
                 }[motion]
    elif motion != "planar":
        code += """\
for (int a = 0; a < 3; ++a) {
    if (!isfinite(U_disturbance(a))) PLANT_ERROR("disturbance[%d] is not finite", a + 1);
    fa[a] = U_disturbance(a);
}
/* at the centre of mass: its moment about P is c x d */
ma[0] = s.c[1] * fa[2] - s.c[2] * fa[1]; ma[1] = s.c[2] * fa[0] - s.c[0] * fa[2]; ma[2] = s.c[0] * fa[1] - s.c[1] * fa[0];
"""
    return code


_PLATFORM_DX = """\
cd_rigid_body(p, &s, X_com_velocity_PTR, X_ATT, X_OMEGA, fa, ma, DX_com_position_PTR, DX_com_velocity_PTR, DX_ATT,
              DX_OMEGA);
"""


def _pointers(params: CdprParameters, code: str) -> str:
    """``code`` with the attitude states' pointers: scalars (size 1) in a planar plant."""
    scalar = _planar(params)
    for token, state in (("DX_ATT", "DX_attitude"), ("DX_OMEGA", "DX_angular_velocity_state"),
                         ("X_ATT", "X_attitude"), ("X_OMEGA", "X_angular_velocity_state")):
        code = code.replace(token, f"&{state}" if scalar else f"{state}_PTR")
    return code


def _common_out(params: CdprParameters, wrench_source: str) -> str:
    """C: every common output; the generalised force of ``wrench_source`` (``cables`` or ``input``)."""
    motion = params.platform.motion
    cables = "for (int i = 0; i < NC; ++i) { Y_cable_length(i) = s.L[i]; Y_cable_velocity(i) = s.Ld[i]; " \
             "Y_cable_tension(i) = s.t[i]; }\n"
    if wrench_source == "input":
        generalised = f"for (int k = 0; k < {params.n_wrench}; ++k) Y_cable_wrench(k) = wq[k];\n"
    else:
        generalised = {"planar": "Y_cable_wrench(0) = s.F[0]; Y_cable_wrench(1) = s.F[1]; Y_cable_wrench(2) = s.M[2];\n",
                       "translational": "for (int a = 0; a < 3; ++a) { Y_cable_wrench(a) = s.F[a]; "
                                        "Y_cable_wrench(3 + a) = s.M[a]; }\n",
                       "spatial": "for (int a = 0; a < 3; ++a) Y_cable_wrench(a) = s.F[a];\n"
                                  "{ double th[3]; cd_rotation_vector(s.q, th); "
                                  "cd_rotation_jacobian(th, s.M, 1, Y_cable_wrench_PTR + 3); }\n"}[motion]
    if motion == "planar":
        pose = """\
Y_pose(0) = s.P[0]; Y_pose(1) = s.P[1]; Y_pose(2) = X_attitude;
Y_velocity(0) = s.vP[0]; Y_velocity(1) = s.vP[1]; Y_velocity(2) = X_angular_velocity_state;
"""
    else:
        pose = """\
for (int a = 0; a < 3; ++a) { Y_position(a) = s.P[a]; Y_angular_velocity(a) = s.ww[a]; Y_pose(a) = s.P[a]; Y_velocity(a) = s.vP[a]; }
cd_rotation_vector(s.q, Y_orientation_PTR);
Y_tilt = atan2(sqrt(s.R[0][2] * s.R[0][2] + s.R[1][2] * s.R[1][2]), s.R[2][2]);
"""
        if motion == "spatial":
            pose += """\
for (int a = 0; a < 3; ++a) Y_pose(3 + a) = Y_orientation(a);
cd_rotation_jacobian(Y_orientation_PTR, s.ww, 2, Y_velocity_PTR + 3);
"""
    return pose + cables + generalised


_DRIVE_OUT = """\
for (int k = 0; k < NDRV; ++k) Y_drive_tension(k) = 0.0;
for (int i = 0; i < NC; ++i) Y_drive_tension(cd_drive[i]) += s.t[i];
"""


def _drive_tension(params: CdprParameters, feedthrough) -> Variable:
    return Variable("drive_tension", "output", "continuous", "N",
                    description="Load on each drive: the sum of its cables' tensions", size=len(params.drives()),
                    feedthrough=feedthrough)


def _definition(params: CdprParameters, kind: str, description: str, variables, states, initialize_c,
                derivatives_c, outputs_c) -> PlantDefinition:
    step = params.plant.internal_step
    return rk4_plant(params.robot.name, kind, f"{params.robot.name} generic CDPR ({params.platform.motion}), "
                     f"{description}; RK4, internal step {step:g} s", variables, states,
                     helpers_c(params, sag=kind == "sag"),
                     _pointers(params, initialize_c), _pointers(params, derivatives_c), _pointers(params, outputs_c),
                     step, AUTHOR)


def _init_platform(params: CdprParameters) -> str:
    return _check_inertia(params) + (_INIT_PLANAR if _planar(params) else _INIT_SPATIAL)


def wrench(params: CdprParameters) -> PlantDefinition:
    """The generalised force in, no cables (debugging; cable lengths kinematic, tensions 0)."""
    variables = _platform_parameters(params) + [
        Variable("wrench", "input", "continuous", _units(params)[2], 0.0,
                 "Generalised force on the platform (the controller's coordinates, about P)", size=params.n_wrench),
    ] + _outputs(params, False, True)
    zero = "const double tin[NC] = {0.0};\n"
    common = _FRAME + _applied(params, True)
    deriv = _check_inertia(params) + common + zero + _cables("tin", "NULL", "NULL") + _PLATFORM_DX
    out = common + zero + _cables("tin", "NULL", "NULL") + _common_out(params, "input")
    return _definition(params, "wrench", "wrench level: input the generalised force on the platform, no cables",
                       variables, _platform_states(params), _init_platform(params), deriv, out)


def ideal_cable(params: CdprParameters) -> PlantDefinition:
    """Tensions in, rigid massless cables."""
    variables = _platform_parameters(params) + [
        Variable("tension", "input", "continuous", "N", 0.0,
                 "Cable tensions (rigid massless cables; negative values are applied as 0)", size=params.n_cables),
    ] + _disturbance(params) + _outputs(params, ("tension",), ("tension",))
    common = """\
double tin[NC];
for (int i = 0; i < NC; ++i) {
    if (!isfinite(U_tension(i))) PLANT_ERROR("tension[%d] is not finite", i + 1);
    tin[i] = U_tension(i) > 0.0 ? U_tension(i) : 0.0;
}
""" + _FRAME + _cables("tin", "NULL", "NULL")
    deriv = _check_inertia(params) + common + _applied(params, False) + _PLATFORM_DX
    out = common + _common_out(params, "cables")
    return _definition(params, "ideal-cable", "ideal-cable level: input cable tensions; rigid massless straight "
                       "cables from their exits (or pulley tangent points) to the attachments",
                       variables, _platform_states(params), _init_platform(params), deriv, out)


def _elastic_tensions(payout: str, payout_velocity: str) -> str:
    return f"""\
double lam[NC], lamd[NC];
for (int i = 0; i < NC; ++i) {{
    const int k = cd_drive[i];
    lam[i] = X_cable_free_length0(i) + {payout.replace('@', 'k')};
    if (!(lam[i] > 0.0)) PLANT_ERROR("cable %d: free length %g m <= 0 (wound in beyond its length)", i + 1, lam[i]);
    lamd[i] = {payout_velocity.replace('@', 'k')};
}}
""" + _cables("NULL", "lam", "lamd")


def winch(params: CdprParameters) -> PlantDefinition:
    """Motor torques in: drives (one per drive of the file, a pair's drive loaded by both
    cables), drums, elastic unilateral cables with pretension."""
    ndrv = len(params.drives())
    variables = (_platform_parameters(params) + elastic_cable_parameters(params.cable, list(params.tension_minima()))
                 + drive_parameters(params.drive) + [motor_torque_variable(ndrv)] + _disturbance(params)
                 + _outputs(params, False, False) + motor_output_variables(ndrv) + [_drive_tension(params, False)])
    states = _platform_states(params) + [
        State("motor_angle_state", ndrv, "rad", 0.0, "Motor angle theta_m (positive winds the cables in)"),
        State("motor_velocity_state", ndrv, "rad/s", 0.0, "Motor velocity"),
        _free_length_state(params),
    ]
    init = _init_platform(params) + CHECK_DRIVE_C + _INIT_FREE_LENGTH
    common = ("const double kt = P_drum_radius / P_gear_ratio;\n" + _FRAME
              + _elastic_tensions("-kt * X_motor_angle_state(@)", "-kt * X_motor_velocity_state(@)"))
    deriv = _check_inertia(params) + common + _applied(params, False) + _PLATFORM_DX + """\
{
    double load[NDRV] = {0.0};
    for (int i = 0; i < NC; ++i) { load[cd_drive[i]] += s.t[i]; DX_cable_free_length0(i) = 0.0; }
    for (int k = 0; k < NDRV; ++k) {
        const double tm = U_motor_torque(k);
        if (!isfinite(tm)) PLANT_ERROR("motor_torque[%d] is not finite", k + 1);
        DX_motor_angle_state(k) = X_motor_velocity_state(k);
        DX_motor_velocity_state(k) = cable_motor_acceleration(p, tm, load[k], X_motor_velocity_state(k));
    }
}
"""
    out = common + _common_out(params, "cables") + _DRIVE_OUT + """\
for (int k = 0; k < NDRV; ++k) { Y_motor_angle(k) = X_motor_angle_state(k); Y_motor_velocity(k) = X_motor_velocity_state(k); }
"""
    return _definition(params, "winch", "winch level: input motor torques; J_m theta'' + B_m theta' + (r_d/n) (sum "
                       "of the drive's tensions) = sat(tau_m), elastic unilateral cables (K = EA/lambda, "
                       "D = damping_time*K, lambda = lambda0 - (r_d/n) theta_m), pretension t_min at x0",
                       variables, states, init, deriv, out)


def split_platform(params: CdprParameters) -> PlantDefinition:
    """The platform of the split level: elastic cables driven by the drive FMU's payouts (one per drive)."""
    ndrv = len(params.drives())
    fed = ("drive_payout", "drive_payout_velocity")
    variables = (_platform_parameters(params) + elastic_cable_parameters(params.cable, list(params.tension_minima())) + [
        Variable("drive_payout", "input", "continuous", "m", 0.0,
                 "Cable paid out by each drive since the start (free length = lambda0 + payout)", size=ndrv),
        Variable("drive_payout_velocity", "input", "continuous", "m/s", 0.0, "d(drive_payout)/dt", size=ndrv),
    ] + _disturbance(params) + _outputs(params, fed, fed) + [_drive_tension(params, fed)])
    states = _platform_states(params) + [_free_length_state(params)]
    init = _init_platform(params) + _INIT_FREE_LENGTH
    common = """\
for (int k = 0; k < NDRV; ++k)
    if (!isfinite(U_drive_payout(k)) || !isfinite(U_drive_payout_velocity(k)))
        PLANT_ERROR("payout of drive %d is not finite", k + 1);
""" + _FRAME + _elastic_tensions("U_drive_payout(@)", "U_drive_payout_velocity(@)")
    deriv = (_check_inertia(params) + common + _applied(params, False) + _PLATFORM_DX
             + "for (int i = 0; i < NC; ++i) DX_cable_free_length0(i) = 0.0;\n")
    out = common + _common_out(params, "cables") + _DRIVE_OUT
    return _definition(params, "split-platform", "split level, platform: elastic unilateral cables driven by the "
                       "drive FMU's payout position/velocity inputs (one per drive), pretension t_min at x0",
                       variables, states, init, deriv, out)



#: the sag level's warm starts relax towards each evaluation's solution at this many per internal step
RELAXATION = 2.0


def _cable_gravity(params: CdprParameters) -> list[float]:
    """The gravity on the cables' weight (world): the platform's, and in a horizontal plane
    (which carries the platform, not the cables) −g along z."""
    platform = params.platform
    if platform.motion == "planar" and platform.plane == "horizontal":
        return [0.0, 0.0, -platform.gravity]
    return [float(v) for v in platform.gravity_vector_3d()]


_SAG_PASS = """\
double hv[2 * NC];
cd_sag_t sg;
for (int k = 0; k < 2 * NC; ++k) hv[k] = X_cable_hv(k);
{
    int code = 0;
    const int bad = cd_sag_cables(p, lam, lamd, DAMPED, WITH_SAG, hv, &s, &sg, &code);
    if (bad > 0) PLANT_ERROR("cable %d has no length (its attachment is at its exit or inside its pulley)", bad);
    if (bad < 0 && code == 0) PLANT_ERROR("cable %d: free length within its pulley's wrap", -bad);
    if (bad < 0) PLANT_ERROR("cable %d: the catenary found no solution (code %d)", -bad, code);
}
"""


def _sag_pass(damped: bool, with_sag: bool) -> str:
    return _SAG_PASS.replace("DAMPED", "1" if damped else "0").replace("WITH_SAG", "1" if with_sag else "0")


def sag(params: CdprParameters) -> PlantDefinition:
    """The winch level with every cable an elastic catenary under its weight (Irvine): the
    platform gets each catenary's end force at its attachment, the drum the tension at its
    exit; the winch level's cable damping added along the chord. The warm start (H, V) of
    every cable is part of the FMU state (``cable_hv``), relaxed towards each evaluation's
    solution, so a step is a function of the state alone (fmi2SetFMUstate repeats it bit for bit)."""
    ndrv, nc = len(params.drives()), params.n_cables
    rate = RELAXATION / params.plant.internal_step
    variables = (_platform_parameters(params) + elastic_cable_parameters(params.cable, list(params.tension_minima())) + [
        Variable("cable_mass_per_length", "parameter", "tunable", "kg/m", params.cable.mass_per_length,
                 "Cable mass per unstretched length; weight w = cable_mass_per_length * |cable_gravity|"),
        Variable("cable_gravity", "parameter", "tunable", "m/s2", _cable_gravity(params),
                 "Gravity on the cables' weight (world; gravity_vector but for a horizontal plane: -g along z)",
                 size=3),
    ] + drive_parameters(params.drive) + [motor_torque_variable(ndrv)] + _disturbance(params)
        + _outputs(params, False, False) + motor_output_variables(ndrv) + [_drive_tension(params, False)] + [
        Variable("cable_exit_tension", "output", "continuous", "N",
                 description="Tension at each cable's exit (the drum's load): |f_A| plus the damping term", size=nc),
        Variable("cable_sag_length", "output", "continuous", "m",
                 description="Sag-induced length: the stretched arc length of each cable's span minus its chord",
                 size=nc),
    ])
    states = _platform_states(params) + [
        State("motor_angle_state", ndrv, "rad", 0.0, "Motor angle theta_m (positive winds the cables in)"),
        State("motor_velocity_state", ndrv, "rad/s", 0.0, "Motor velocity"),
        _free_length_state(params),
        State("cable_hv", 2 * nc, "N", 0.0,
              "Catenary warm start (H, V) of each cable (horizontal, vertical tension at the attachment), "
              f"relaxed at rate {rate:g}/s towards each evaluation's solution; changes results only at the "
              "solver's tolerance"),
    ]
    lengths = """\
double lam[NC], lamd[NC];
for (int i = 0; i < NC; ++i) {
    const int k = cd_drive[i];
    lam[i] = X_cable_free_length0(i) - kt * X_motor_angle_state(k);
    if (!(lam[i] > 0.0)) PLANT_ERROR("cable %d: free length %g m <= 0 (wound in beyond its length)", i + 1, lam[i]);
    lamd[i] = -kt * X_motor_velocity_state(k);
}
"""
    check = """\
if (!(P_cable_mass_per_length >= 0.0) || !cd_all_finite(P_cable_gravity_PTR, 3))
    PLANT_ERROR("cable_mass_per_length must be >= 0 and cable_gravity finite");
"""
    init = _init_platform(params) + CHECK_DRIVE_C + check + _INIT_FREE_LENGTH + """\
{   /* the warm starts at x0: cold solves */
    const double kt = P_drum_radius / P_gear_ratio;
""" + _FRAME + lengths + """\
    double hv[2 * NC] = {0.0};
    cd_sag_t sg;
    int code = 0;
    const int bad = cd_sag_cables(p, lam, lamd, 0, 0, hv, &s, &sg, &code);
    if (bad > 0) PLANT_ERROR("cable %d has no length at x0", bad);
    if (bad < 0) PLANT_ERROR("cable %d: the catenary at x0 found no solution (code %d)", -bad, code);
    for (int k = 0; k < 2 * NC; ++k) X_cable_hv(k) = hv[k];
}
"""
    common = "const double kt = P_drum_radius / P_gear_ratio;\n" + _FRAME + lengths
    deriv = _check_inertia(params) + check + common + _sag_pass(True, False) + _applied(params, False) \
        + _PLATFORM_DX + f"""\
for (int k = 0; k < 2 * NC; ++k) DX_cable_hv(k) = (hv[k] - X_cable_hv(k)) * {rate!r};
{{
    double load[NDRV] = {{0.0}};
    for (int i = 0; i < NC; ++i) {{ load[cd_drive[i]] += sg.ta[i]; DX_cable_free_length0(i) = 0.0; }}
    for (int k = 0; k < NDRV; ++k) {{
        const double tm = U_motor_torque(k);
        if (!isfinite(tm)) PLANT_ERROR("motor_torque[%d] is not finite", k + 1);
        DX_motor_angle_state(k) = X_motor_velocity_state(k);
        DX_motor_velocity_state(k) = cable_motor_acceleration(p, tm, load[k], X_motor_velocity_state(k));
    }}
}}
"""
    out = common + _sag_pass(True, True) + _common_out(params, "cables") + """\
for (int k = 0; k < NDRV; ++k) Y_drive_tension(k) = 0.0;
for (int i = 0; i < NC; ++i) {
    Y_drive_tension(cd_drive[i]) += sg.ta[i];
    Y_cable_exit_tension(i) = sg.ta[i];
    Y_cable_sag_length(i) = sg.sag[i];
}
for (int k = 0; k < NDRV; ++k) { Y_motor_angle(k) = X_motor_angle_state(k); Y_motor_velocity(k) = X_motor_velocity_state(k); }
"""
    return _definition(params, "sag", "sag level: the winch level with every cable an elastic catenary under its "
                       "weight w = cable_mass_per_length |g| (Irvine, Cable Structures, 1981): end forces at the "
                       "attachment and the exit (the drum's load), the winch's damping along the chord, slack "
                       "cables hanging; warm starts (H, V) in the FMU state",
                       variables, states, init, deriv, out)
