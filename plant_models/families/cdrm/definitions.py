"""fmugen plant definitions of the CDRM at four fidelity levels (``docs/families/cdrm.md``).

Each function returns the :class:`~plant_models.fmugen.PlantDefinition` of one FMU; every
robot parameter becomes an FMU parameter whose start value comes from the robot file; the C
physics lives in :mod:`plant_models.families.cdrm.physics_c`, the shared drive and elastic
cable in :mod:`plant_models.cable`. The levels are assembled in
:mod:`plant_models.families.cdrm` (the family).

Output names are the same at every level: ``q``, ``qd``, ``qdd``, ``cable_length``,
``cable_velocity``, ``cable_tension``, ``tip_position``, ``drive_torque`` (+ ``motor_angle``,
``motor_velocity`` where motors exist).
"""

from __future__ import annotations

import textwrap

from plant_models.cable.fmu_parts import (
    CHECK_DRIVE_C,
    drive_parameters,
    elastic_cable_parameters,
    motor_output_variables,
    motor_torque_variable,
)
from plant_models.family import fmu_model_name
from plant_models.fmugen import PlantDefinition, State, Variable

from .physics_c import helpers_c, workspace_size

#: Default integrator substep (s) per FMU kind. See ``internal_step_note``.
INTERNAL_STEP = {"joint-torque": 5e-4, "ideal-cable": 1e-3, "motor-cable": 1e-3,
                 "split-arm": 1e-3, "split-drive": 1.0e-3}

#: Integrator per FMU kind: the cable levels are stiff (hole friction in its slip band).
INTEGRATOR = {"joint-torque": "rk4", "ideal-cable": "ros34pw2", "motor-cable": "ros34pw2",
              "split-arm": "ros34pw2"}


def _arm_parameters(params) -> list[Variable]:
    g, i, f = params.geometry, params.inertia, params.friction
    n = params.robot.n_joints
    nd = 2 * n
    return [
        Variable("link_pitch", "parameter", "fixed", "m", g.link_pitch, "Distance between universal-joint centres"),
        Variable("disc_offset", "parameter", "fixed", "m", g.disc_offset, "a: disc distance from the nearest joint centre"),
        Variable("disc_radius", "parameter", "fixed", "m", g.disc_radius, "r: radius of the circle of disc holes"),
        Variable("drum_to_base_length", "parameter", "fixed", "m", g.drum_to_base_length,
                 "Constant cable length from drum to the base disc"),
        Variable("gravity", "parameter", "tunable", "m/s2", list(g.gravity), "Gravity in the base frame", size=3),
        Variable("link_mass", "parameter", "tunable", "kg", i.link_mass, "Mass of every link"),
        Variable("link_com_offset", "parameter", "tunable", "m", i.link_com_offset,
                 "Link CoM distance along the link axis from its joint centre"),
        Variable("link_inertia", "parameter", "tunable", "kg.m2", list(i.link_inertia),
                 "Link principal inertia about its CoM (x, y, z)", size=3),
        Variable("cross_mass", "parameter", "tunable", "kg", i.cross_mass, "Universal-joint cross mass (at the joint centre)"),
        Variable("cross_inertia", "parameter", "tunable", "kg.m2", list(i.cross_inertia),
                 "Cross principal inertia (x, y, z)", size=3),
        Variable("payload_mass", "parameter", "tunable", "kg", 0.0, "Point mass at the tip (link_pitch beyond the last joint)"),
        Variable("joint_viscous", "parameter", "tunable", "N.m.s/rad", f.joint_viscous, "Viscous joint friction F_v"),
        Variable("q0", "parameter", "fixed", "rad", [0.0] * nd, "Initial joint angles", size=nd),
        Variable("qd0", "parameter", "fixed", "rad/s", [0.0] * nd, "Initial joint velocities", size=nd),
    ]


def _hole_friction_parameters(params) -> list[Variable]:
    f = params.friction
    return [
        Variable("hole_coefficient", "parameter", "tunable", "", f.hole_coefficient, "mu: capstan friction at disc holes"),
        Variable("hole_slip_speed", "parameter", "tunable", "m/s", f.hole_slip_speed, "v_s of the saturated sign sat(Ld/v_s)"),
    ]


def _arm_outputs(n: int, qdd_feedthrough, tension_feedthrough) -> list[Variable]:
    nd, nc = 2 * n, 3 * n
    return [
        Variable("q", "output", "continuous", "rad", description="Joint angles (u1 pitch, u1 yaw, u2 pitch, ...)", size=nd),
        Variable("qd", "output", "continuous", "rad/s", description="Joint velocities", size=nd),
        Variable("qdd", "output", "continuous", "rad/s2", description="Joint accelerations (plant forward dynamics)",
                 size=nd, feedthrough=qdd_feedthrough),
        Variable("cable_length", "output", "continuous", "m", description="Drum-to-anchor cable length L(q)", size=nc),
        Variable("cable_velocity", "output", "continuous", "m/s", description="dL/dt = (dL/dq) qd", size=nc),
        Variable("cable_tension", "output", "continuous", "N", description="Applied (drum-side) cable tension, >= 0",
                 size=nc, feedthrough=tension_feedthrough),
        Variable("tip_position", "output", "continuous", "m", description="Tip position in the base frame", size=3),
        Variable("drive_torque", "output", "continuous", "N.m",
                 description="Joint torques the drive applies: the cables' by virtual work (the tau input at "
                             "joint-torque level)", size=nd, feedthrough=tension_feedthrough or qdd_feedthrough),
    ]


def _joint_states(n: int) -> list[State]:
    return [State("joint_angle", 2 * n, "rad", 0.0, "q"), State("joint_velocity", 2 * n, "rad/s", 0.0, "qd")]


_INIT_JOINTS = """\
for (int i = 0; i < ND; ++i) { X_joint_angle(i) = P_q0(i); X_joint_velocity(i) = P_qd0(i); }
if (!(P_link_mass > 0.0)) PLANT_ERROR("link_mass must be > 0 (got %g)", P_link_mass);
if (P_cross_mass < 0.0 || P_payload_mass < 0.0) PLANT_ERROR("masses must be >= 0");
"""

_DYNAMICS = """\
{
    int bad = 0;
    if (!cd_all_finite(tau, ND)) PLANT_ERROR("joint torque is not finite");
    if (cd_qdd(p, st, X_joint_velocity_PTR, tau, QDD, &bad))
        PLANT_ERROR("mass matrix not positive definite (pivot %d); check inertia parameters", bad + 1);
}
"""

# outputs_c of the cable levels: qdd memoised with the cached terms for the tensions t
_DYNAMICS_MEMO = """\
{
    int bad = 0;
    if (!cd_all_finite(tau, ND)) PLANT_ERROR("joint torque is not finite");
    if (cd_qdd_memo(p, w, st, X_joint_velocity_PTR, t, tau, QDD, &bad))
        PLANT_ERROR("mass matrix not positive definite (pivot %d); check inertia parameters", bad + 1);
}
"""

# Rosenbrock-W preparation (jacobian_c): the derivative at x as in derivatives_c plus the
# factorisation of M - hg*(dtau/dqd - F_v) (see physics_c, cd_rw_prepare)
_DYNAMICS_JAC = """\
{
    int bad = 0;
    if (!cd_all_finite(tau, ND)) PLANT_ERROR("joint torque is not finite");
    if (cd_qdd_memo(p, w, st, X_joint_velocity_PTR, t, tau, DX_joint_velocity_PTR, &bad))
        PLANT_ERROR("mass matrix not positive definite (pivot %d); check inertia parameters", bad + 1);
    if (cd_rw_prepare(p, st->M, A, hg, w))
        PLANT_ERROR("Rosenbrock-W matrix M - h*gamma*dtau/dqd is singular");
}
"""

_SOLVE = """\
double *x = v; /* the X_ macros address the state-sized vector v */
cd_rw_solve(w, X_joint_velocity_PTR);
"""

_GEOMETRY_OUT = """\
for (int i = 0; i < ND; ++i) { Y_q(i) = X_joint_angle(i); Y_qd(i) = X_joint_velocity(i); }
for (int c = 0; c < NC; ++c) { Y_cable_length(c) = cg->L[c]; Y_cable_velocity(c) = cg->Ld[c]; }
cd_tip_position(p, cq, sq, Y_tip_position_PTR);
"""


def internal_step_note(kind: str, step: float) -> str:
    if kind in ("motor-cable", "split-arm", "ideal-cable"):
        why = ("Rosenbrock-W ROS34PW2 (order 3, L-stable) with the Jacobian d(qdd)/d(qd) of hole friction, cable "
               "damping and joint friction: the hole friction inside its slip band |dL/dt| < v_s is a stiff damping "
               "(eigenvalues to about -4600 1/s at the reference end pose) that limits explicit RK4 to 5e-4 s; the "
               "elastic-cable modes (<= ~380 rad/s) are resolved at 1e-3 s")
    else:
        why = "RK4; rigid body chain only; energy error over 2 s of free swing below 1e-6"
    return f"internal step {step:g} s ({why})"


def _definition(name, description, kind, variables, states, initialize_c, derivatives_c, outputs_c, n,
                jacobian_c: str = "") -> PlantDefinition:
    step = INTERNAL_STEP[kind]
    integrator = INTEGRATOR[kind]
    # state-only terms (trig, cable geometry, M, bias): computed per stage in derivatives_c;
    # outputs_c and jacobian_c share them through the workspace cache (physics_c)
    ptrs = "const double *cq = st->cq, *sq = st->sq;\nconst cd_cables_t *cg = &st->cg;\n(void)cg;\n"
    cables = int(kind != "joint-torque")  # joint-torque derivatives need no cable geometry
    local = (f"cd_terms_t st_;\ncd_terms(p, X_joint_angle_PTR, X_joint_velocity_PTR, &st_, {cables});\n"
             "const cd_terms_t *st = &st_;\n" + ptrs
             + "#define CD_CAPSTAN(t) cd_capstan(p, &st_.cg, (t), st_.gam, NULL)\n")
    cached = ("const cd_terms_t *st = cd_terms_cached(p, x, X_joint_angle_PTR, X_joint_velocity_PTR, w);\n"
              + ptrs + "#define CD_CAPSTAN(t) ((void)0)\n")
    end = "#undef CD_CAPSTAN\n"
    derivatives_c = local + textwrap.dedent(derivatives_c) + end
    outputs_c = cached + textwrap.dedent(outputs_c) + end
    if jacobian_c:
        jacobian_c = cached + textwrap.dedent(jacobian_c) + end
    n_p = sum(v.size for v in variables if v.causality == "parameter") + 1  # + internal_step
    nws = workspace_size(n, n_p, sum(s.size for s in states))
    rosw = integrator == "ros34pw2"
    return PlantDefinition(
        name=name,
        description=f"{description}; {internal_step_note(kind, step)}",
        variables=tuple(variables),
        states=tuple(states),
        helpers_c=helpers_c(n),
        initialize_c=textwrap.dedent(initialize_c),
        derivatives_c=textwrap.dedent(derivatives_c),
        outputs_c=textwrap.dedent(outputs_c),
        internal_step=step,
        integrator=integrator,
        jacobian_c=jacobian_c if rosw else "",
        solve_c=_SOLVE if rosw else "",
        workspace_size=nws,
        default_step=1e-3,
        stop_time=1.0,
        author="cdrm-cosim plant_models.families.cdrm",
    )


def joint_torque(params) -> PlantDefinition:
    n = params.robot.n_joints
    variables = _arm_parameters(params) + [
        Variable("tau", "input", "continuous", "N.m", 0.0, "Joint torques (no cables at this level)", size=2 * n),
    ] + _arm_outputs(n, True, False)
    deriv = "double tau[ND];\nfor (int i = 0; i < ND; ++i) { tau[i] = U_tau(i); DX_joint_angle(i) = X_joint_velocity(i); }\n"
    deriv += "#define QDD DX_joint_velocity_PTR\n" + _DYNAMICS + "#undef QDD\n"
    out = "double tau[ND];\nfor (int i = 0; i < ND; ++i) tau[i] = U_tau(i);\n"
    out += _GEOMETRY_OUT
    out += "for (int c = 0; c < NC; ++c) Y_cable_tension(c) = 0.0;\n"
    out += "for (int i = 0; i < ND; ++i) Y_drive_torque(i) = tau[i];\n#define QDD Y_qdd_PTR\n" + _DYNAMICS + "#undef QDD\n"
    return _definition(fmu_model_name(params.robot.name, "joint-torque"),
                       f"{params.robot.name} CDRM, joint-torque level: inputs tau, rigid body chain (CRBA + RNEA), "
                       "no cables (cable_tension = 0, cable_length kinematic)",
                       "joint-torque", variables, _joint_states(n), _INIT_JOINTS, deriv, out, n)


# CD_CAPSTAN(t): the capstan gradients of the cables with t != 0 (derivatives_c); a no-op
# where the cached terms already hold them for every cable (outputs_c, jacobian_c)
_TENSION_FORCES = """\
double tau[ND];
for (int i = 0; i < ND; ++i) tau[i] = 0.0;
CD_CAPSTAN(t);
cd_cable_torques(cg, st->gam, NULL, t, NULL, tau, NULL);
"""

# jacobian_c variant: also A = dtau/dqd; needs dtdv[c] = dt_c/dLd_c (declared by the level)
_TENSION_FORCES_JAC = """\
double tau[ND], A[ND * ND];
for (int i = 0; i < ND; ++i) tau[i] = 0.0;
for (int e = 0; e < ND * ND; ++e) A[e] = 0.0;
cd_cable_torques(cg, st->gam, st->phi, t, dtdv, tau, A);
"""


def ideal_cable(params) -> PlantDefinition:
    n = params.robot.n_joints
    variables = (_arm_parameters(params) + _hole_friction_parameters(params) + [
        Variable("tension", "input", "continuous", "N", 0.0,
                 "Drum-side cable tensions (rigid cables; negative values are applied as 0)", size=3 * n),
    ] + _arm_outputs(n, True, True))
    common = """\
    double t[NC];
    for (int c = 0; c < NC; ++c) {
        if (!isfinite(U_tension(c))) PLANT_ERROR("tension[%d] is not finite", c + 1);
        t[c] = U_tension(c) > 0.0 ? U_tension(c) : 0.0;
    }
    """
    pre = textwrap.dedent(common)
    common = pre + _TENSION_FORCES
    deriv = common + "for (int i = 0; i < ND; ++i) DX_joint_angle(i) = X_joint_velocity(i);\n"
    jac = (pre + "double dtdv[NC];\nfor (int c = 0; c < NC; ++c) dtdv[c] = 0.0; /* tensions are inputs */\n"
           + _TENSION_FORCES_JAC + "for (int i = 0; i < ND; ++i) DX_joint_angle(i) = X_joint_velocity(i);\n"
           + _DYNAMICS_JAC)
    deriv += "#define QDD DX_joint_velocity_PTR\n" + _DYNAMICS + "#undef QDD\n"
    out = common + _GEOMETRY_OUT + "for (int c = 0; c < NC; ++c) Y_cable_tension(c) = t[c];\n"
    out += "for (int i = 0; i < ND; ++i) Y_drive_torque(i) = tau[i];\n#define QDD Y_qdd_PTR\n" + _DYNAMICS_MEMO + "#undef QDD\n"
    return _definition(fmu_model_name(params.robot.name, "ideal-cable"),
                       f"{params.robot.name} CDRM, ideal-cable level: inputs drum-side tensions, rigid cables, "
                       "capstan hole friction, cable forces by virtual work on the segment lengths",
                       "ideal-cable", variables, _joint_states(n), _INIT_JOINTS, deriv, out, n, jac)


_INIT_FREE_LENGTH = """\
if (!(P_axial_stiffness > 0.0)) PLANT_ERROR("axial_stiffness must be > 0 (got %g)", P_axial_stiffness);
if (P_t_min < 0.0) PLANT_ERROR("t_min must be >= 0 (got %g)", P_t_min);
{
    cd_cables_t cg;
    double cq[ND], sq[ND];
    cd_trig(X_joint_angle_PTR, cq, sq);
    cd_cable_geometry(p, cq, sq, X_joint_velocity_PTR, &cg);
    /* t_min = (EA / lam0) (L(q0) - lam0)  ->  lam0 = EA L / (EA + t_min) */
    for (int c = 0; c < NC; ++c)
        X_cable_free_length0(c) = P_axial_stiffness * cg.L[c] / (P_axial_stiffness + P_t_min);
}
"""


def _free_length_state(n: int) -> State:
    return State("cable_free_length0", 3 * n, "m", 1.0,
                 "Free cable length lambda0 at zero payout, set at initialisation for pretension t_min")


def motor_cable(params) -> PlantDefinition:
    n = params.robot.n_joints
    nc = 3 * n
    variables = (_arm_parameters(params) + _hole_friction_parameters(params) + elastic_cable_parameters(params.cable, params.tension.t_min)
                 + drive_parameters(params.drive) + [
                     motor_torque_variable(nc)] + _arm_outputs(n, False, False) + motor_output_variables(nc))
    states = _joint_states(n) + [
        State("motor_angle_state", nc, "rad", 0.0, "Motor angle theta_m"),
        State("motor_velocity_state", nc, "rad/s", 0.0, "Motor velocity"),
        _free_length_state(n),
    ]
    init = _INIT_JOINTS + CHECK_DRIVE_C + _INIT_FREE_LENGTH
    common = """\
    double t[NC];
    const double kt = P_drum_radius / P_gear_ratio;
    for (int c = 0; c < NC; ++c) {
        const double lam = X_cable_free_length0(c) - kt * X_motor_angle_state(c);
        if (!(lam > 0.0)) PLANT_ERROR("cable %d: free length %g m <= 0 (wound in beyond its length)", c + 1, lam);
        t[c] = cable_elastic_tension(p, cg->L[c], cg->Ld[c], lam, -kt * X_motor_velocity_state(c));
    }
    """
    pre = textwrap.dedent(common)
    common = pre + _TENSION_FORCES
    motor_dx = """\
for (int i = 0; i < ND; ++i) DX_joint_angle(i) = X_joint_velocity(i);
for (int c = 0; c < NC; ++c) {
    const double tm = U_motor_torque(c);
    if (!isfinite(tm)) PLANT_ERROR("motor_torque[%d] is not finite", c + 1);
    DX_motor_angle_state(c) = X_motor_velocity_state(c);
    DX_motor_velocity_state(c) = cable_motor_acceleration(p, tm, t[c], X_motor_velocity_state(c));
    DX_cable_free_length0(c) = 0.0;
}
"""
    jac = (pre.replace("double t[NC];", "double t[NC], dtdv[NC];").replace(
        "X_motor_velocity_state(c));\n", "X_motor_velocity_state(c));\n    dtdv[c] = cable_elastic_dtdv(p, lam, t[c]);\n")
        + _TENSION_FORCES_JAC + motor_dx + _DYNAMICS_JAC)
    assert "dtdv[c] = cable_elastic_dtdv" in jac
    deriv = common + motor_dx + "#define QDD DX_joint_velocity_PTR\n" + _DYNAMICS + "#undef QDD\n"
    out = common + _GEOMETRY_OUT + """\
for (int c = 0; c < NC; ++c) {
    Y_cable_tension(c) = t[c];
    Y_motor_angle(c) = X_motor_angle_state(c);
    Y_motor_velocity(c) = X_motor_velocity_state(c);
}
for (int i = 0; i < ND; ++i) Y_drive_torque(i) = tau[i];\n#define QDD Y_qdd_PTR
""" + _DYNAMICS_MEMO + "#undef QDD\n"
    return _definition(fmu_model_name(params.robot.name, "motor-cable"),
                       f"{params.robot.name} CDRM, motor-cable level: inputs motor torques; motors, drums, elastic "
                       "unilateral cables (K = EA/lambda, D = damping_time*K, lambda = lambda0 - (r_d/n) theta_m), "
                       "pretension t_min at q0, capstan hole friction",
                       "motor-cable", variables, states, init, deriv, out, n, jac)


def split_arm(params) -> PlantDefinition:
    n = params.robot.n_joints
    nc = 3 * n
    fed = ("cable_payout", "cable_payout_velocity")
    variables = (_arm_parameters(params) + _hole_friction_parameters(params) + elastic_cable_parameters(params.cable, params.tension.t_min) + [
        Variable("cable_payout", "input", "continuous", "m", 0.0,
                 "Cable paid out by each drum since the start (free length = lambda0 + payout)", size=nc),
        Variable("cable_payout_velocity", "input", "continuous", "m/s", 0.0, "d(cable_payout)/dt", size=nc),
    ] + _arm_outputs(n, fed, fed))
    states = _joint_states(n) + [_free_length_state(n)]
    init = _INIT_JOINTS + _INIT_FREE_LENGTH
    common = """\
    double t[NC];
    for (int c = 0; c < NC; ++c) {
        const double lam = X_cable_free_length0(c) + U_cable_payout(c);
        if (!isfinite(lam) || !isfinite(U_cable_payout_velocity(c))) PLANT_ERROR("payout of cable %d is not finite", c + 1);
        if (!(lam > 0.0)) PLANT_ERROR("cable %d: free length %g m <= 0 (wound in beyond its length)", c + 1, lam);
        t[c] = cable_elastic_tension(p, cg->L[c], cg->Ld[c], lam, U_cable_payout_velocity(c));
    }
    """
    pre = textwrap.dedent(common)
    common = pre + _TENSION_FORCES
    arm_dx = """\
for (int i = 0; i < ND; ++i) DX_joint_angle(i) = X_joint_velocity(i);
for (int c = 0; c < NC; ++c) DX_cable_free_length0(c) = 0.0;
"""
    jac = (pre.replace("double t[NC];", "double t[NC], dtdv[NC];").replace(
        "U_cable_payout_velocity(c));\n", "U_cable_payout_velocity(c));\n    dtdv[c] = cable_elastic_dtdv(p, lam, t[c]);\n")
        + _TENSION_FORCES_JAC + arm_dx + _DYNAMICS_JAC)
    assert "dtdv[c] = cable_elastic_dtdv" in jac
    deriv = common + arm_dx + "#define QDD DX_joint_velocity_PTR\n" + _DYNAMICS + "#undef QDD\n"
    out = common + _GEOMETRY_OUT + "for (int c = 0; c < NC; ++c) Y_cable_tension(c) = t[c];\n"
    out += "for (int i = 0; i < ND; ++i) Y_drive_torque(i) = tau[i];\n#define QDD Y_qdd_PTR\n" + _DYNAMICS_MEMO + "#undef QDD\n"
    return _definition(fmu_model_name(params.robot.name, "split-arm"),
                       f"{params.robot.name} CDRM split level, arm: manipulator + elastic unilateral cables driven "
                       "by payout position/velocity inputs, pretension t_min at q0, capstan hole friction",
                       "split-arm", variables, states, init, deriv, out, n, jac)
