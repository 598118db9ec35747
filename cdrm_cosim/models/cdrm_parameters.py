"""CDRM robot files: the typed, validated parameter set of MODELS.md §1 (SI units).

A robot file is TOML with the tables below. ``extends = "cdrm8"`` at the top level takes every
value from that robot file and overrides what this one sets (used for the 12..24 DOF
variants). Names resolve to ``plant_models/robots/<name>.toml``; anything else is a path.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from cdrm_cosim.config import (
    ConfigError,
    checked,
    from_table,
    length,
    non_negative,
    positive,
    read_toml_extending,
)


@dataclass(frozen=True)
class RobotSection:
    """Identity and size: ``n_joints`` universal joints give 2·n_joints DOF, 3·n_joints cables."""

    name: str
    model: str = checked(lambda v: None if v == "cdrm" else f"must be 'cdrm', got {v!r}")
    n_joints: int = checked(positive)
    description: str = ""


@dataclass(frozen=True)
class Geometry:
    """Link pitch ℓ, disc offset a, disc-hole radius r (m); gravity (m/s²) in the base frame."""

    link_pitch: float = checked(positive)
    disc_offset: float = checked(positive)
    disc_radius: float = checked(positive)
    gravity: tuple[float, ...] = checked(length(3))
    drum_to_base_length: float = checked(non_negative)


@dataclass(frozen=True)
class Inertia:
    """Link i: mass (kg), CoM offset c along the link axis from joint centre i (m), principal
    inertia about the CoM (kg·m², link axes x, y, z); the universal-joint cross: mass and
    principal inertia about joint centre i."""

    link_mass: float = checked(positive)
    link_com_offset: float = checked(non_negative)
    link_inertia: tuple[float, ...] = checked(lambda v: length(3)(v) or non_negative(v))
    cross_mass: float = checked(non_negative)
    cross_inertia: tuple[float, ...] = checked(lambda v: length(3)(v) or non_negative(v))


@dataclass(frozen=True)
class Friction:
    """Viscous joint friction F_v (N·m·s/rad); hole friction μ (-) and its slip speed v_s (m/s),
    paper Eq. 17-20."""

    joint_viscous: float = checked(non_negative)
    hole_coefficient: float = checked(non_negative)
    hole_slip_speed: float = checked(positive)


@dataclass(frozen=True)
class Tension:
    """Cable tension bounds (N) of the allocation, paper Eq. 61."""

    t_min: float = checked(non_negative)
    t_max: float = checked(positive)


@dataclass(frozen=True)
class Drive:
    """Drum radius (m), gear ratio (-), motor inertia (kg·m²), motor damping (N·m·s/rad),
    motor torque limit (N·m); paper Eq. 9, 46."""

    drum_radius: float = checked(positive)
    gear_ratio: float = checked(positive)
    motor_inertia: float = checked(positive)
    motor_damping: float = checked(non_negative)
    motor_torque_max: float = checked(positive)


@dataclass(frozen=True)
class Cable:
    """Elastic cable: axial stiffness EA (N); damping D = damping_time · K (s)."""

    axial_stiffness: float = checked(positive)
    damping_time: float = checked(non_negative)


@dataclass(frozen=True)
class ReferenceMotion:
    """The paper's quintic rest-to-rest test motion (rad, s) for this robot (Eq. 62)."""

    q_start: tuple[float, ...]
    q_end: tuple[float, ...]
    duration: float = checked(positive)


@dataclass(frozen=True)
class CdrmParameters:
    """Every parameter of a CDRM robot file."""

    robot: RobotSection
    geometry: Geometry
    inertia: Inertia
    friction: Friction
    tension: Tension
    drive: Drive
    cable: Cable
    reference_motion: ReferenceMotion

    @property
    def n_dof(self) -> int:
        return 2 * self.robot.n_joints

    @property
    def n_cables(self) -> int:
        return 3 * self.robot.n_joints


ROBOTS_DIR = resources.files("plant_models") / "robots"


def robot_path(name_or_path: str | Path) -> Path:
    """Resolve a shipped robot name (``cdrm8``) or a file path to a path."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists() or "/" in str(name_or_path):
        return candidate
    return Path(str(ROBOTS_DIR / f"{name_or_path}.toml"))


def shipped_robot_names() -> list[str]:
    """Names of the robot files shipped in ``plant_models/robots``."""
    return sorted(p.name[: -len(".toml")] for p in ROBOTS_DIR.iterdir() if p.name.endswith(".toml"))


def _resolve_base(name: str, directory: Path) -> Path:
    """``extends`` names a shipped robot or a file (relative to the extending file)."""
    candidate = robot_path(name)
    if not candidate.is_absolute() and not candidate.exists():
        candidate = directory / candidate
    return candidate


def load_parameters(name_or_path: str | Path) -> CdrmParameters:
    """Load and validate a CDRM robot file; any problem raises a one-line ConfigError."""
    path = robot_path(name_or_path)
    if not path.exists() and path.parent == Path(str(ROBOTS_DIR)):
        shipped = ", ".join(shipped_robot_names())
        raise ConfigError(name_or_path, "", f"no such robot file or shipped robot (shipped: {shipped})")
    table = read_toml_extending(path, _resolve_base)
    params: CdrmParameters = from_table(CdrmParameters, table, path)
    _check_consistency(params, path)
    return params


def _check_consistency(p: CdrmParameters, path: Path) -> None:
    """Cross-field checks that a single field's check cannot see."""
    if p.tension.t_min > p.tension.t_max:
        raise ConfigError(
            path, "tension.t_min", f"t_min = {p.tension.t_min} N exceeds t_max = {p.tension.t_max} N"
        )
    if 2 * p.geometry.disc_offset >= p.geometry.link_pitch:
        raise ConfigError(
            path, "geometry.disc_offset", "two disc offsets must be shorter than the link pitch"
        )
    for key in ("q_start", "q_end"):
        values = getattr(p.reference_motion, key)
        if len(values) != p.n_dof:
            raise ConfigError(
                path,
                f"reference_motion.{key}",
                f"must have n_dof = {p.n_dof} entries, got {len(values)}",
            )
