"""Generic CDPR robot files (``[robot] model = "cdpr"``): the typed, validated parameter set
of a rigid platform pulled by n cables (SI units, ``docs/families/cdpr.md``).

World frame {O}; the platform frame {P} has its origin at the platform's reference point P
(the point whose position the pose gives). The file's ``[platform] motion`` declares the
pattern:

- ``planar``: the platform moves in the world x-y plane, pose (x, y, φ), φ about z; points
  have 2 coordinates; ``plane = "vertical"`` puts gravity along −y, ``"horizontal"`` normal
  to the plane (carried by the plane: no effect on the motion);
- ``spatial``: 6 DOF, pose (P, θ) with θ the rotation vector of {P} in {O}; gravity along −z;
- ``translational``: the cables (parallel pairs, as in the LCDR) hold the rotation; the
  controller's pose is P alone, the plant stays 6-DOF so a tilt shows; gravity along −z.

Each ``[[cables]]`` entry: ``exit`` (world; an eyelet, or with ``pulley`` the point D where
the cable arrives at a swivelling pulley along its ``axis``), ``attachment`` (platform
frame, from P), ``drive`` (1-based; cables naming one drive are wound on one drum: a
parallel pair), ``t_min`` / ``t_max`` (N: the cable's own tension bounds; either left out is
the ``[tension]`` table's). The pulley's geometry is in :func:`pulley_exit`'s docstring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from plant_models.cable.parameters import (
    FORCE_MAX,
    GRAVITY_MAX,
    INERTIA_MAX,
    LENGTH_MAX,
    MASS_MAX,
    Drive,
    ElasticCable,
    Tension,
    length_check,
)
from plant_models.datafiles import (
    ConfigError,
    ParameterError,
    at_least,
    at_most,
    checked,
    from_table,
    magnitude,
    non_negative,
    positive,
)
from plant_models.families.cdpr.statics import check_home_statics
from plant_models.robot_files import RobotSection

#: the motion patterns, with the pose coordinates the controller sees (n_dof) and the rows
#: of the structure matrix (n_wrench): planar (x, y, φ), spatial (P, θ), translational P
MOTIONS = {"planar": (3, 3), "spatial": (6, 6), "translational": (3, 6)}
#: two points closer than this (m) coincide
COINCIDENT = 1e-6
#: below this rotation angle (rad) the coefficients of T(θ) (ω = T θ̇) are their Taylor series
SMALL_ANGLE = 0.05
#: a pair sharing a drive must be a parallelogram to this (m): exit_a − exit_b = attachment_a − attachment_b
PARALLELOGRAM = 1e-9


def _in_set(*names: str):
    def check(value):
        return None if value in names else f"must be one of {', '.join(map(repr, names))}, got {value!r}"
    return check


def _dims(*sizes: int):
    def check(value):
        return None if len(value) in sizes else f"must have {' or '.join(map(str, sizes))} entries, got {len(value)}"
    return check


@dataclass(frozen=True)
class Pulley:
    """A swivelling pulley at a cable's exit: ``axis`` (world, any length: normalised), the
    direction the cable travels along the swivel axis as it arrives at D = ``exit``; ``radius``
    r (m) of the pulley, whose centre is r from D towards the cable's platform side."""

    axis: tuple[float, ...] = checked(_dims(2, 3), magnitude(LENGTH_MAX))
    radius: float = length_check()


@dataclass(frozen=True)
class Cable:
    """One cable: frame exit point (m, world), platform attachment (m, platform frame, from
    P), the 1-based drive that winds it (default: its own), an optional swivelling pulley, its
    own tension bounds t_min / t_max (N; default: the file's ``[tension]``)."""

    exit: tuple[float, ...] = checked(_dims(2, 3), magnitude(LENGTH_MAX, " m"))
    attachment: tuple[float, ...] = checked(_dims(2, 3), magnitude(LENGTH_MAX, " m"))
    drive: int | None = checked(at_least(1), at_most(1000), default=None)
    pulley: Pulley | None = None
    t_min: float | None = checked(non_negative, at_most(FORCE_MAX, " N"), default=None)
    t_max: float | None = checked(positive, at_most(FORCE_MAX, " N"), default=None)


@dataclass(frozen=True)
class Platform:
    """The rigid platform: motion pattern, plane (planar only), mass m (kg), centre of mass
    r_g from P (m, platform frame), inertia about the centre of mass (kg·m², platform axes:
    planar [I_zz]; otherwise [I_xx, I_yy, I_zz, I_xy, I_xz, I_yz], the tensor's entries),
    gravity g (m/s²), home pose (the controller's q; default zeros), ``suspended`` (gravity
    keeps the cables taut: fewer cables than a fully constrained robot needs are allowed)."""

    motion: str = checked(_in_set(*MOTIONS))
    mass: float = checked(positive, at_most(MASS_MAX, " kg"))
    inertia: tuple[float, ...] = checked(_dims(1, 6), magnitude(INERTIA_MAX, " kg·m²"))
    plane: str = checked(_in_set("vertical", "horizontal"), default="vertical")
    centre_of_mass: tuple[float, ...] = checked(_dims(2, 3), magnitude(LENGTH_MAX, " m"), default=(0.0, 0.0, 0.0))
    gravity: float = checked(non_negative, at_most(GRAVITY_MAX, " m/s²"), default=9.81)
    home: tuple[float, ...] | None = checked(magnitude(LENGTH_MAX), default=None)
    suspended: bool = False

    @property
    def dimension(self) -> int:
        """Coordinates of a point in the file: 2 for a planar robot, else 3."""
        return 2 if self.motion == "planar" else 3

    def __post_init__(self):
        d = self.dimension
        if self.motion != "planar" and self.plane != "vertical":
            raise ParameterError("plane", "only a planar robot has a plane")
        if len(self.centre_of_mass) not in (d, 3) or (len(self.centre_of_mass) == 3 and d == 2
                                                      and self.centre_of_mass[2] != 0.0):
            raise ParameterError("centre_of_mass", f"must have {d} entries for a {self.motion} robot")
        want = 1 if d == 2 else 6
        if len(self.inertia) != want:
            raise ParameterError("inertia", f"must have {want} entries for a {self.motion} robot "
                                 + ("([I_zz])" if d == 2 else "([I_xx, I_yy, I_zz, I_xy, I_xz, I_yz])"))
        if np.linalg.eigvalsh(inertia_tensor(self.inertia)).min() <= 0.0:
            raise ParameterError("inertia", f"the inertia tensor {list(self.inertia)} is not positive definite")
        n_dof = MOTIONS[self.motion][0]
        if self.home is not None and len(self.home) != n_dof:
            raise ParameterError("home", f"must have {n_dof} entries (the {self.motion} pose), got {len(self.home)}")
        if self.suspended and self.gravity_vector_3d()[self.gravity_axis] == 0.0:
            raise ParameterError("suspended", "a suspended robot needs gravity in its plane of motion")

    @property
    def gravity_axis(self) -> int:
        """The world axis gravity acts along (its minus direction): y for a planar robot, else z."""
        return 1 if self.motion == "planar" else 2

    def gravity_vector_3d(self) -> np.ndarray:
        """The gravity acceleration acting on the motion (m/s², world): (0, −g, 0) for a
        vertical planar robot, 0 for a horizontal one, (0, 0, −g) otherwise."""
        out = np.zeros(3)
        if not (self.motion == "planar" and self.plane == "horizontal"):
            out[self.gravity_axis] = -self.gravity
        return out


def inertia_tensor(values: tuple[float, ...]) -> np.ndarray:
    """The 3 × 3 inertia tensor (kg·m²) of ``[I_zz]`` (planar: I_xx = I_yy = I_zz, unused) or
    ``[I_xx, I_yy, I_zz, I_xy, I_xz, I_yz]``."""
    if len(values) == 1:
        return np.eye(3) * values[0]
    ixx, iyy, izz, ixy, ixz, iyz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _point3(values: tuple[float, ...]) -> np.ndarray:
    return np.array(tuple(values) + (0.0,) * (3 - len(values)), dtype=float)


@dataclass(frozen=True)
class PlantSettings:
    """The plant FMUs' integration: the RK4 substep (s) of every level's FMUs (an FMU
    parameter, ``internal_step``, that an experiment may change). 1 ms suits a robot whose
    fastest mode is below ~100 rad/s; a small, stiffly held platform needs less
    (``docs/families/cdpr.md``, "Internal step")."""

    internal_step: float = checked(positive, at_most(1e-2, " s"), default=1e-3)


#: kg/m: a cable's mass per length beyond this is a typing slip (a 50 mm steel rope is ~10 kg/m)
MASS_PER_LENGTH_MAX = 1e2


@dataclass(frozen=True)
class CdprCable(ElasticCable):
    """The shared elastic cable plus its mass per unstretched length (kg/m; default 0: weightless),
    the weight w = mass_per_length · g of the ``sag`` level's catenaries (the other levels ignore it)."""

    mass_per_length: float = checked(non_negative, at_most(MASS_PER_LENGTH_MAX, " kg/m"), default=0.0)


@dataclass(frozen=True)
class CdprParameters:
    """Every parameter of a generic CDPR robot file."""

    robot: RobotSection
    platform: Platform
    cables: tuple[Cable, ...]
    tension: Tension
    drive: Drive
    cable: CdprCable
    plant: PlantSettings = field(default_factory=PlantSettings)

    @property
    def n_dof(self) -> int:
        """Pose coordinates the controller sees (3, 6 or 3: see :data:`MOTIONS`)."""
        return MOTIONS[self.platform.motion][0]

    @property
    def n_wrench(self) -> int:
        """Rows of the structure matrix."""
        return MOTIONS[self.platform.motion][1]

    @property
    def n_cables(self) -> int:
        return len(self.cables)

    def exits(self) -> np.ndarray:
        """Exit points D_i (n × 3, m, world; z = 0 for a planar robot)."""
        return np.array([_point3(c.exit) for c in self.cables])

    def attachments(self) -> np.ndarray:
        """Attachment points b_i (n × 3, m, platform frame, from P)."""
        return np.array([_point3(c.attachment) for c in self.cables])

    def pulley_axes(self) -> np.ndarray:
        """Unit swivel axes a_i (n × 3, world); zero rows for eyelets."""
        out = np.zeros((self.n_cables, 3))
        for i, c in enumerate(self.cables):
            if c.pulley is not None:
                axis = _point3(c.pulley.axis)
                out[i] = axis / np.linalg.norm(axis)
        return out

    def pulley_radii(self) -> np.ndarray:
        """Pulley radii r_i (m); 0 for eyelets."""
        return np.array([0.0 if c.pulley is None else c.pulley.radius for c in self.cables])

    def centre_of_mass(self) -> np.ndarray:
        """r_g (3, m, platform frame, from P)."""
        return _point3(self.platform.centre_of_mass)

    def inertia_tensor(self) -> np.ndarray:
        """The inertia tensor about the centre of mass (3 × 3, kg·m², platform axes)."""
        return inertia_tensor(self.platform.inertia)

    def tension_minima(self) -> np.ndarray:
        """Each cable's lower tension bound t_min,i (n, N): its own ``t_min``, else ``[tension] t_min``."""
        return np.array([self.tension.t_min if c.t_min is None else c.t_min for c in self.cables], dtype=float)

    def tension_maxima(self) -> np.ndarray:
        """Each cable's upper tension bound t_max,i (n, N): its own ``t_max``, else ``[tension] t_max``."""
        return np.array([self.tension.t_max if c.t_max is None else c.t_max for c in self.cables], dtype=float)

    def drive_of_cable(self) -> tuple[int, ...]:
        """The 0-based drive of each cable."""
        if all(c.drive is None for c in self.cables):
            return tuple(range(self.n_cables))
        return tuple(c.drive - 1 for c in self.cables)

    def drives(self) -> tuple[tuple[int, ...], ...]:
        """The cables (0-based) each drive winds, in drive order."""
        of = self.drive_of_cable()
        return tuple(tuple(i for i, k in enumerate(of) if k == d) for d in range(max(of) + 1))

    def home_pose(self) -> np.ndarray:
        """The controller's home pose q (zeros unless the file's ``home``)."""
        home = self.platform.home
        return np.zeros(self.n_dof) if home is None else np.array(home, dtype=float)

    def home_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """P (3, m) and R (3 × 3) of the home pose: the 6-DOF plant's start."""
        q = self.home_pose()
        motion = self.platform.motion
        if motion == "planar":
            return np.array([q[0], q[1], 0.0]), rotation_matrix(np.array([0.0, 0.0, q[2]]))
        if motion == "spatial":
            return q[:3].copy(), rotation_matrix(q[3:])
        return q.copy(), np.eye(3)


def rotation_matrix(theta) -> np.ndarray:
    """R = exp([θ]×) = I + (sin θ/θ) [θ]× + ((1 − cos θ)/θ²) [θ]×² of a rotation vector θ (rad),
    Rodrigues' formula (series below θ = 1e-8); scalar arithmetic, so the controller side
    compiles this very function with numba."""
    x, y, z = theta[0], theta[1], theta[2]
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-8:
        s, c = 1.0 - angle * angle / 6.0, 0.5 - angle * angle / 24.0
    else:
        s, c = math.sin(angle) / angle, (1.0 - math.cos(angle)) / (angle * angle)
    r = np.empty((3, 3))
    r[0, 0], r[0, 1], r[0, 2] = 1.0 - c * (y * y + z * z), -s * z + c * x * y, s * y + c * x * z
    r[1, 0], r[1, 1], r[1, 2] = s * z + c * x * y, 1.0 - c * (x * x + z * z), -s * x + c * y * z
    r[2, 0], r[2, 1], r[2, 2] = -s * y + c * x * z, s * x + c * y * z, 1.0 - c * (x * x + y * y)
    return r


def pulley_exit(exit_point, axis, radius: float, point):
    """The swivelling pulley's geometry for the attachment at ``point`` (world, m); written
    in scalar arithmetic on the arrays' elements, so the controller side compiles this very
    function with numba.

    The cable arrives at D (``exit_point``) travelling along the unit swivel axis a; the
    pulley (radius r) swivels about a so that its plane holds the attachment B. With
    v = B − D, v_a = a·v, v_⊥ = v − v_a a, e = v_⊥/|v_⊥|: centre C = D + r e; in the pulley
    plane (ξ along e, η along a, from C) B is at (ρ, η) = (|v_⊥| − r, v_a), d = |(ρ, η)|;
    the cable wraps from D over the wrap angle β = arccos(−r/d) − atan2(η, ρ) (in [0, 2π))
    and leaves at the tangent point T = C + r(−cos β e + sin β a) along the straight
    segment of length l = √(d² − r²). Returns (T_x, T_y, T_z, β, l) (m, rad, m); l = −1 if B
    is on the swivel axis or inside the pulley's circle (no tangent)."""
    v0, v1, v2 = point[0] - exit_point[0], point[1] - exit_point[1], point[2] - exit_point[2]
    along = axis[0] * v0 + axis[1] * v1 + axis[2] * v2
    p0, p1, p2 = v0 - along * axis[0], v1 - along * axis[1], v2 - along * axis[2]
    distance = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    if distance < COINCIDENT:
        return 0.0, 0.0, 0.0, 0.0, -1.0
    e0, e1, e2 = p0 / distance, p1 / distance, p2 / distance
    rho = distance - radius
    d = math.sqrt(rho * rho + along * along)
    if not d > radius:
        return 0.0, 0.0, 0.0, 0.0, -1.0
    beta = (math.acos(-radius / d) - math.atan2(along, rho)) % (2.0 * math.pi)
    c, s = radius * (1.0 - math.cos(beta)), radius * math.sin(beta)
    return (exit_point[0] + c * e0 + s * axis[0], exit_point[1] + c * e1 + s * axis[1],
            exit_point[2] + c * e2 + s * axis[2], beta, math.sqrt(d * d - radius * radius))


def home_structure(params: CdprParameters) -> np.ndarray:
    """W (6 × n) at the home pose: column i = (u_i, ρ_i × u_i), u_i the unit vector from B_i
    towards the cable's exit (or its pulley's tangent point), ρ_i = R b_i; ValueError(i) for
    a cable i with no length at home."""
    p, rotation = params.home_frame()
    exits, attachments, axes, radii = params.exits(), params.attachments(), params.pulley_axes(), params.pulley_radii()
    columns = []
    for i in range(params.n_cables):
        rho = rotation @ attachments[i]
        b = p + rho
        if radii[i] > 0.0:
            *start, _beta, straight = pulley_exit(exits[i], axes[i], radii[i], b)
            if straight < 0.0:
                raise ValueError(i)
            start = np.array(start)
        else:
            start = exits[i]
        d = start - b
        n = math.sqrt(float(d @ d))
        if n < COINCIDENT:
            raise ValueError(i)
        u = d / n
        columns.append(np.concatenate((u, np.cross(rho, u))))
    return np.array(columns).T


def _rows(params: CdprParameters) -> list[int]:
    """The rows of W the pattern must span: planar (F_x, F_y, M_z); translational and spatial all 6."""
    return [0, 1, 5] if params.platform.motion == "planar" else list(range(6))


def parameters_from_table(table: dict, path: Path) -> CdprParameters:
    """Validate a CDPR robot file's table (``extends`` merged); one-line ConfigError on any problem."""
    params: CdprParameters = from_table(CdprParameters, table, path)
    platform, dim = params.platform, params.platform.dimension
    for i, c in enumerate(params.cables):
        for key, values in (("exit", c.exit), ("attachment", c.attachment)) + (
                (("pulley.axis", c.pulley.axis),) if c.pulley else ()):
            if len(values) != dim:
                raise ConfigError(path, f"cables[{i}].{key}", f"must have {dim} entries for a {platform.motion} robot")
        if c.pulley is not None and math.hypot(*c.pulley.axis) < COINCIDENT:
            raise ConfigError(path, f"cables[{i}].pulley.axis", "must not be zero")
    for i, (low, high) in enumerate(zip(params.tension_minima(), params.tension_maxima())):
        if low > high:
            c = params.cables[i]
            key = "t_min" if c.t_min is not None else "t_max"
            other = "" if c.t_min is not None and c.t_max is not None else \
                f" ({'t_max' if key == 't_min' else 't_min'} from [tension])"
            raise ConfigError(path, f"cables[{i}].{key}", f"t_min = {low:g} N exceeds t_max = {high:g} N{other}")
    if params.n_cables < 1:
        raise ConfigError(path, "cables", "a robot needs at least one cable")
    needed = params.n_wrench + 1
    if not platform.suspended and params.n_cables < needed:
        raise ConfigError(path, "cables", f"a fully constrained {platform.motion} robot needs at least {needed} "
                          f"cables, got {params.n_cables} (declare [platform] suspended = true for a suspended one)")
    exits = params.exits()
    for i in range(params.n_cables):
        for j in range(i):
            if np.linalg.norm(exits[i] - exits[j]) < COINCIDENT:
                raise ConfigError(path, f"cables[{i}].exit", f"coincides with the exit of cables[{j}] "
                                  f"({list(params.cables[i].exit)} m)")
    declared = [c.drive is not None for c in params.cables]
    if any(declared) and not all(declared):
        raise ConfigError(path, f"cables[{declared.index(False)}].drive",
                          "either every cable names its drive or none does")
    of = params.drive_of_cable()
    missing = sorted(set(range(max(of) + 1)) - set(of))
    if missing:
        raise ConfigError(path, "cables", f"drive {missing[0] + 1} winds no cable (drives are numbered 1..{max(of) + 1})")
    attachments = params.attachments()
    for cables in params.drives():
        first = cables[0]
        for other in cables[1:]:
            for c in (first, other):
                if params.cables[c].pulley is not None:
                    raise ConfigError(path, f"cables[{c}].pulley", "a cable sharing a drive must leave from an eyelet")
            gap = (exits[other] - exits[first]) - (attachments[other] - attachments[first])
            if np.linalg.norm(gap) > PARALLELOGRAM:
                raise ConfigError(path, f"cables[{other}].drive",
                                  f"shares drive {of[first] + 1} with cables[{first}] but the two are no parallel pair "
                                  "(exit and attachment differences must be equal; a drive winds one platform's pair)")
    try:
        structure = home_structure(params)
    except ValueError as err:
        i = err.args[0]
        raise ConfigError(path, f"cables[{i}]", "has no length at the home pose (its attachment is at its exit or "
                          "inside its pulley)") from None
    if not platform.suspended and np.linalg.matrix_rank(structure[_rows(params)], tol=1e-9) < len(_rows(params)):
        raise ConfigError(path, "cables", "the cables cannot hold every direction of the wrench at the home pose "
                          "(structure matrix rank-deficient)")
    check_home_statics(params, structure, _rows(params), path)
    return params
