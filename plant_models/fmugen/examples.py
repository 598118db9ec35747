"""Small example plants: used by the generator's tests and the orchestrator's tests."""

from __future__ import annotations

from dataclasses import replace

from .definition import PlantDefinition, State, Variable


def mass_spring_damper(m: float = 1.0, k: float = 100.0, c: float = 2.0, x0: float = 0.1, v0: float = 0.0,
                       internal_step: float = 1e-4, name: str = "MassSpringDamper") -> PlantDefinition:
    """m x'' + c x' + k x = force.

    Parameters m [kg], k [N/m], c [N.s/m] (tunable), x0 [m], v0 [m/s] (fixed,
    initial state); input force [N]; outputs position [m], velocity [m/s]
    (state-only) and acceleration [m/s2] (direct feed-through of force).
    """
    return PlantDefinition(
        name=name,
        description="Linear mass-spring-damper: m*x'' + c*x' + k*x = force",
        variables=(
            Variable("m", "parameter", "tunable", "kg", m, "Mass"),
            Variable("k", "parameter", "tunable", "N/m", k, "Spring stiffness"),
            Variable("c", "parameter", "tunable", "N.s/m", c, "Viscous damping"),
            Variable("x0", "parameter", "fixed", "m", x0, "Initial position"),
            Variable("v0", "parameter", "fixed", "m/s", v0, "Initial velocity"),
            Variable("force", "input", "continuous", "N", 0.0, "External force on the mass"),
            Variable("position", "output", "continuous", "m", description="Position x"),
            Variable("velocity", "output", "continuous", "m/s", description="Velocity v"),
            Variable("acceleration", "output", "continuous", "m/s2", description="Acceleration (feed-through)",
                     feedthrough=True),
        ),
        states=(State("x", unit="m", description="Position"), State("v", unit="m/s", description="Velocity")),
        initialize_c="X_x = P_x0;\nX_v = P_v0;",
        helpers_c=(
            "static double msd_accel(const double *p, const double *u, const double *x)\n"
            "{\n    return (U_force - P_c * X_v - P_k * X_x) / P_m;\n}"
        ),
        derivatives_c=(
            'if (!(P_m > 0.0)) PLANT_ERROR("mass m must be positive (m=%g)", P_m);\n'
            "DX_x = X_v;\n"
            "DX_v = msd_accel(p, u, x);"
        ),
        outputs_c="Y_position = X_x;\nY_velocity = X_v;\nY_acceleration = msd_accel(p, u, x);",
        internal_step=internal_step,
        default_step=1e-3,
        stop_time=2.0,
    )


def first_order_lag(time_constant: float = 0.5, gain: float = 2.0, y0: float = 0.0,
                    internal_step: float = 1e-4, name: str = "FirstOrderLag") -> PlantDefinition:
    """T y' + y = K u; output y (state-only)."""
    return PlantDefinition(
        name=name,
        description="First-order lag: T*y' + y = K*u",
        variables=(
            Variable("T", "parameter", "tunable", "s", time_constant, "Time constant"),
            Variable("K", "parameter", "tunable", "", gain, "Static gain"),
            Variable("y0", "parameter", "fixed", "", y0, "Initial output"),
            Variable("u", "input", "continuous", "", 0.0, "Input"),
            Variable("y", "output", "continuous", "", description="Lagged output"),
        ),
        states=(State("y_state", description="Lag state"),),
        initialize_c="X_y_state = P_y0;",
        derivatives_c=(
            'if (!(P_T > 0.0)) PLANT_ERROR("time constant T must be positive (T=%g)", P_T);\n'
            "DX_y_state = (P_K * U_u - X_y_state) / P_T;"
        ),
        outputs_c="Y_y = X_y_state;",
        internal_step=internal_step,
        default_step=1e-3,
        stop_time=3.0,
    )


def threshold_error_plant(threshold: float = 1.0, rate: float = 1.0, name: str = "ThresholdError") -> PlantDefinition:
    """x' = rate; derivatives signal an error once x exceeds ``threshold``.

    Exists to test error propagation: doStep must return fmi2Error and log
    the message rather than crash.
    """
    return PlantDefinition(
        name=name,
        description="Test plant whose derivatives fail when x > threshold",
        variables=(
            Variable("threshold", "parameter", "tunable", "m", threshold, "Error threshold"),
            Variable("rate", "parameter", "tunable", "m/s", rate, "Constant rate"),
            Variable("pos", "output", "continuous", "m", description="x"),
        ),
        states=(State("x", unit="m", start=0.0),),
        derivatives_c=(
            'if (X_x > P_threshold) PLANT_ERROR("x=%g exceeded threshold %g", X_x, P_threshold);\n'
            "DX_x = P_rate;"
        ),
        outputs_c="Y_pos = X_x;",
        internal_step=1e-3,
    )


def stiff_mass_spring_damper(m: float = 1.0, k: float = 100.0, c: float = 1e4, x0: float = 0.1,
                             jacobian: str = "exact", integrator: str = "ros34pw2", internal_step: float = 1e-3,
                             name: str = "StiffMSD") -> PlantDefinition:
    """The mass-spring-damper of :func:`mass_spring_damper` integrated by a Rosenbrock-W
    method (``integrator="ros34pw2"`` or ``"ros2"``), with strong damping by default: eigenvalues about
    -k/c and -c/m (-0.01 and -1e4 1/s), far outside RK4's stability at 1 ms.

    ``jacobian="exact"``: J = [[0, 1], [-k/m, -c/m]]; ``"damping"``: only the damping entry
    -c/m (an approximate J, which a W-method allows without loss of order).  The workspace
    holds (I - hg J)^-1 (2x2).  ``integrator="rk4"`` builds the same plant with RK4.
    """
    base = mass_spring_damper(m=m, k=k, c=c, x0=x0, internal_step=internal_step, name=name)
    if integrator == "rk4":
        return replace(base, description=base.description + " (stiff, RK4)")
    if jacobian == "exact":
        j = "const double j10 = -P_k / P_m, j11 = -P_c / P_m, j01 = 1.0;"
    elif jacobian == "damping":
        j = "const double j10 = 0.0, j11 = -P_c / P_m, j01 = 0.0;"
    else:
        raise ValueError(f"jacobian must be 'exact' or 'damping', got {jacobian!r}")
    jac = (base.derivatives_c + "\n" + j + "\n"
           "/* I - hg J = [[1, -hg j01], [-hg j10, 1 - hg j11]] */\n"
           "const double a = 1.0, b = -hg * j01, cc = -hg * j10, d = 1.0 - hg * j11, det = a * d - b * cc;\n"
           'if (!(det != 0.0)) PLANT_ERROR("I - h*gamma*J is singular");\n'
           "w[0] = d / det; w[1] = -b / det; w[2] = -cc / det; w[3] = a / det;")
    solve = "const double v0 = v[0], v1 = v[1];\nv[0] = w[0] * v0 + w[1] * v1;\nv[1] = w[2] * v0 + w[3] * v1;"
    return replace(base, description=base.description + f" (stiff, {integrator.upper()}, {jacobian} Jacobian)",
                   integrator=integrator, jacobian_c=jac, solve_c=solve, workspace_size=4)


EXAMPLES = {"mass_spring_damper": mass_spring_damper, "first_order_lag": first_order_lag}
