"""A tiny robot family defined outside the package, for the test that a new family needs no
edit of any generic file: a one-cable pendulum (robot file ``pendulum_robots/pendulum1.toml``).

θ is the rod angle from the downward vertical; the mass sits at p = ℓ(sin θ, −cos θ); the cable
runs from the winch W to p with length L = |W − p|, ∂L/∂θ = (p − W)·ℓ(cos θ, sin θ)/L; the
dynamics are m ℓ² θ̈ + m g ℓ sin θ + b θ̇ = τ, with τ = −t ∂L/∂θ from the cable tension t.
Plant levels: ``joint-torque`` (input ``tau``) and ``ideal-cable`` (input ``tension``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdrm_cosim.cable.protocol import CableRobot
from cdrm_cosim.family import Family
from plant_models.cable.parameters import Tension
from plant_models.datafiles import checked, from_table, length, non_negative, positive
from plant_models.family import PlantFamily, PlantLevel, fmu_model_name
from plant_models.fmugen import PlantDefinition, State, Variable
from plant_models.robot_files import RobotSection


@dataclass(frozen=True)
class Geometry:
    rod_length: float = checked(positive)
    winch: tuple[float, ...] = checked(length(2))
    gravity: float = checked(non_negative)


@dataclass(frozen=True)
class Inertia:
    mass: float = checked(positive)
    pivot_damping: float = checked(non_negative)


@dataclass(frozen=True)
class PendulumParameters:
    robot: RobotSection
    geometry: Geometry
    inertia: Inertia
    tension: Tension


def parameters_from_table(table: dict, path: Path) -> PendulumParameters:
    return from_table(PendulumParameters, table, path)


# --- plant side: the FMUs -----------------------------------------------------------------------
_HELPERS = """
static double pendulum_dL(const double *p, double theta, double *L)
{
    const double px = P_rod_length * sin(theta), py = -P_rod_length * cos(theta);
    const double dx = px - P_winch_x, dy = py - P_winch_y;
    *L = sqrt(dx * dx + dy * dy);
    return (dx * P_rod_length * cos(theta) + dy * P_rod_length * sin(theta)) / *L;
}
"""


def _definition(params: PendulumParameters, level: str, torque_c: str, input_variable: Variable) -> PlantDefinition:
    g, i = params.geometry, params.inertia
    dynamics = ("double L, dL = pendulum_dL(p, X_angle, &L);\n(void)dL;\n" + torque_c
                + "const double qdd = (tau - P_mass * P_gravity * P_rod_length * sin(X_angle) - P_pivot_damping * "
                  "X_rate) / (P_mass * P_rod_length * P_rod_length);\n")
    return PlantDefinition(
        name=fmu_model_name(params.robot.name, level),
        description=f"one-cable pendulum, {level} level",
        variables=(
            Variable("rod_length", "parameter", "fixed", "m", g.rod_length),
            Variable("winch_x", "parameter", "fixed", "m", g.winch[0]),
            Variable("winch_y", "parameter", "fixed", "m", g.winch[1]),
            Variable("gravity", "parameter", "tunable", "m/s2", g.gravity),
            Variable("mass", "parameter", "tunable", "kg", i.mass),
            Variable("pivot_damping", "parameter", "tunable", "N.m.s/rad", i.pivot_damping),
            input_variable,
            Variable("q", "output", "continuous", "rad", description="rod angle"),
            Variable("qd", "output", "continuous", "rad/s", description="rod angular velocity"),
            Variable("cable_length", "output", "continuous", "m", description="winch-to-mass length"),
            Variable("cable_tension", "output", "continuous", "N", description="applied tension", feedthrough=True),
        ),
        states=(State("angle", unit="rad"), State("rate", unit="rad/s")),
        helpers_c=_HELPERS,
        derivatives_c=dynamics + "DX_angle = X_rate;\nDX_rate = qdd;\n",
        outputs_c=dynamics + "(void)qdd;\nY_q = X_angle;\nY_qd = X_rate;\nY_cable_length = L;\nY_cable_tension = t;\n",
        internal_step=1e-3,
    )


def _joint_torque(params):
    return {"plant": _definition(params, "joint-torque", "const double t = 0.0, tau = U_tau;\n",
                                 Variable("tau", "input", "continuous", "N.m", 0.0, "torque at the pivot"))}


def _ideal_cable(params):
    return {"plant": _definition(params, "ideal-cable",
                                 "const double t = U_tension > 0.0 ? U_tension : 0.0, tau = -t * dL;\n",
                                 Variable("tension", "input", "continuous", "N", 0.0, "cable tension"))}


PLANT = PlantFamily(
    name="pendulum",
    description="one-cable pendulum (a family defined by the tests)",
    parameters_from_table=parameters_from_table,
    robots_dir=Path(__file__).resolve().parent / "pendulum_robots",
    levels={"joint-torque": PlantLevel("joint-torque", "pivot torque in", _joint_torque),
            "ideal-cable": PlantLevel("ideal-cable", "cable tension in", _ideal_cable)},
)


# --- controller side -----------------------------------------------------------------------------
class PendulumModel(CableRobot):
    """The controller's pendulum: the same equations in numpy."""

    def __init__(self, params: PendulumParameters, source: Path | None = None):
        super().__init__(params, source)
        self.n_dof, self.n_cables = 1, 1
        self.dof_names, self.cable_names = ["theta"], ["cable"]

    def _position(self, theta: float) -> np.ndarray:
        length = self.params.geometry.rod_length
        return np.array([length * np.sin(theta), -length * np.cos(theta)])

    def cable_lengths(self, q):
        return np.array([np.linalg.norm(self._position(q[0]) - self.params.geometry.winch)])

    def cable_jacobian(self, q):
        offset = self._position(q[0]) - self.params.geometry.winch
        tangent = self.params.geometry.rod_length * np.array([np.cos(q[0]), np.sin(q[0])])
        return np.array([[offset @ tangent / np.linalg.norm(offset)]])

    def structure_matrix(self, q, qd=None):
        return -self.cable_jacobian(q).T

    def inverse_dynamics(self, q, qd, qdd, payload=0.0):
        g, i = self.params.geometry, self.params.inertia
        mass = i.mass + payload
        return np.array([mass * g.rod_length ** 2 * qdd[0] + mass * g.gravity * g.rod_length * np.sin(q[0])
                         + i.pivot_damping * qd[0]])


def draw(model: PendulumModel, pose, ax=None):
    import matplotlib.pyplot as plt

    ax = ax or plt.figure().add_subplot()
    mass = model._position(float(pose[0]))
    ax.plot([0.0, mass[0]], [0.0, mass[1]], "k-")
    ax.plot([model.params.geometry.winch[0], mass[0]], [model.params.geometry.winch[1], mass[1]], "b-")
    return ax


FAMILY = Family(plant=PLANT, model=PendulumModel, draw=draw)
