"""CASPR model import: a single-link CASPR model (its bodies XML and cables XML) as a generic
CDPR robot file (``[robot] model = "cdpr"``; ``docs/families/cdpr.md``, section 8).

CASPR (Lau et al., https://github.com/darwinlau/CASPR) describes a cable robot in XML files
under ``data/model_config/models``: ``<bodies_system>`` with one ``<link_rigid>`` per link
(its ``<joint type=… q_initial=…>``, ``<physical>`` mass, ``com_location``, ``inertia ref=…``,
``<parent>`` location) and ``<cables default_cable_set=…>`` with ``<cable_set id=…>`` sets of
cables, each with ``force_min``/``force_max`` and two attachments (a base point on link 0, or a
``base_rotating_pulley``, and a point on link 1). Only the numbers carry over; this module is
our own reading of that schema.

The conversion (what maps to what, and the defaults for what CASPR lacks) is
:func:`convert`; :func:`import_caspr` reads, converts, writes and loads the result through the
robot-file registry (no family is imported here: the file is checked by the family its
``[robot] model`` names). Every problem with the input is a one-line
:class:`~plant_models.datafiles.ConfigError` naming the XML file and the element.
"""

from __future__ import annotations

from collections import Counter

import math
import re
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from plant_models.datafiles import ConfigError

#: CASPR's gravity (SystemModel.GRAVITY_CONSTANT, m/s², along −z of its world frame)
CASPR_GRAVITY = 9.81

#: CASPR joint type → (motion pattern, plane, rows of the map M from CASPR's axes to ours).
#: Planar: our (X, Y, Z) = M (x, y, z), a proper rotation; the platform turns about M's third
#: row's CASPR axis, so φ = ±θ (:data:`PLANAR_SIGN`)
JOINTS = {
    "SPATIAL_EULER_XYZ": ("spatial", None, ((1, 0, 0), (0, 1, 0), (0, 0, 1))),
    "T_XYZ": ("translational", None, ((1, 0, 0), (0, 1, 0), (0, 0, 1))),
    "PLANAR_XY": ("planar", "horizontal", ((1, 0, 0), (0, 1, 0), (0, 0, 1))),   # gravity −z: normal to the plane
    "PLANAR_XZ": ("planar", "vertical", ((1, 0, 0), (0, 0, 1), (0, -1, 0))),    # X = x, Y = z (gravity −Y)
    "PLANAR_YZ": ("planar", "vertical", ((0, 1, 0), (0, 0, 1), (1, 0, 0))),     # X = y, Y = z
}
#: the CASPR rotation axis of each planar joint (RelRotationMatrix: about z, +y, +x)
PLANAR_AXIS = {"PLANAR_XY": (0, 0, 1), "PLANAR_XZ": (0, 1, 0), "PLANAR_YZ": (1, 0, 0)}
#: the number of joint coordinates (q_initial entries) of each supported joint
JOINT_DOFS = {"SPATIAL_EULER_XYZ": 6, "T_XYZ": 3, "PLANAR_XY": 3, "PLANAR_XZ": 3, "PLANAR_YZ": 3}
#: CASPR cable models that are a driven straight cable (a linear spring's K is not carried over)
DRIVEN_CABLES = ("cable_ideal", "cable_linear_spring")
#: CASPR cable elements that exist but have no counterpart here, with the reason
UNSUPPORTED_CABLES = {
    "cable_passive_linear_spring": "a passive spring is no driven cable",
    "cable_vsd_torsion_spring": "a variable-stiffness drive has no counterpart in the robot file",
    "cable_vsd_flexure_linear": "a variable-stiffness drive has no counterpart in the robot file",
    "cable_vsd_polynomial": "a variable-stiffness drive has no counterpart in the robot file",
}

# --- the defaults for what CASPR does not describe (docs/families/cdpr.md, section 8) -----
#: drum radius (m) and gear ratio: k_t = r_d / n = 5 mm of cable per motor radian
DEFAULT_DRUM_RADIUS, DEFAULT_GEAR_RATIO = 0.05, 10.0
#: motor + drum inertia (kg·m²; 4 kg reflected on the cable at k_t = 5 mm/rad) and damping (N·m·s/rad)
DEFAULT_MOTOR_INERTIA, DEFAULT_MOTOR_DAMPING = 1.0e-4, 1.0e-3
#: the motor torque limit holds this multiple of t_max through the drum (margin for acceleration)
TORQUE_MARGIN = 1.5
#: EA is chosen so that t_max strains the cable this much (0.5 %: a steel wire rope near its limit)
STRAIN_AT_T_MAX = 0.005
#: cable damping D = damping_time · K (s)
DEFAULT_DAMPING_TIME = 2.0e-3
#: the plant's RK4 substeps tried, largest first (s): 1 ms divided by 1, 2, 4, 5, 10, 20, 40, 50
#: and 100 (a whole number of substeps per 1-ms tick); the first with ω h below the limits is taken
STEP_LADDER = (1e-3, 5e-4, 2.5e-4, 2e-4, 1e-4, 5e-5, 2.5e-5, 2e-5, 1e-5)
#: exits that coincide (closer than the family's 1 µm) are spread this far apart (m), along the
#: direction between their cables' attachments: the robot file needs distinct exits
SPLIT_EXITS = 1.0e-3
#: two points closer than this (m) coincide (the cdpr family's rule)
COINCIDENT = 1e-6
#: ω_elastic h (elastic cables and drives, winch level) and ω_geometric h (the tension-loaded
#: rigid platform, ideal-cable level: its energy drift) must stay below these
ELASTIC_OMEGA_H, GEOMETRIC_OMEGA_H = 0.1, 0.025


@dataclass
class Pulley:
    """A CASPR ``base_rotating_pulley``: the fixed point where the cable enters, its radius and
    the cable's direction as it enters (``cable_entry_vector``)."""

    radius: float
    axis: np.ndarray


@dataclass
class Cable:
    """One CASPR cable: base point (world), body point (from the link's joint frame), bounds."""

    name: str
    kind: str
    exit: np.ndarray
    attachment: np.ndarray
    force_min: float
    force_max: float
    reference: str
    pulley: Pulley | None = None


@dataclass
class Body:
    """CASPR's one rigid link."""

    name: str
    joint: str
    q_initial: np.ndarray
    mass: float
    com: np.ndarray
    inertia_com: np.ndarray          # 3 × 3 about the centre of mass, link axes
    inertia_reference: str
    parent_location: np.ndarray


@dataclass
class CasprModel:
    """A read CASPR model: the body, the chosen cable set and where they came from."""

    bodies_path: Path
    cables_path: Path
    body: Body
    cable_set: str
    cables: list[Cable]
    cable_sets: list[str] = field(default_factory=list)


# --- reading ------------------------------------------------------------------------------

def _parse(path: Path, root_tag: str) -> ET.Element:
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(path, "", "file not found") from None
    except OSError as err:
        raise ConfigError(path, "", f"cannot read: {err.strerror or err}") from None
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise ConfigError(path, "", f"not an XML file ({err})") from None
    if root.tag != root_tag:
        raise ConfigError(path, f"<{root.tag}>", f"the root element must be <{root_tag}> (a CASPR "
                          f"{'bodies' if root_tag == 'bodies_system' else 'cables'} file)")
    return root


def _child(path: Path, element: ET.Element, tag: str, where: str) -> ET.Element:
    found = element.find(tag)
    if found is None:
        raise ConfigError(path, where, f"missing <{tag}>")
    return found


def _numbers(path: Path, text: str | None, where: str, count: int | None = None) -> np.ndarray:
    words = (text or "").split()
    try:
        values = np.array([float(w) for w in words], dtype=float)
    except ValueError:
        raise ConfigError(path, where, f"not a list of numbers: {' '.join(words)[:60]!r}") from None
    if count is not None and values.size != count:
        raise ConfigError(path, where, f"must have {count} numbers, got {values.size}")
    if not np.all(np.isfinite(values)):
        raise ConfigError(path, where, "must be finite (no NaN or inf)")
    return values


def _number(path: Path, element: ET.Element, tag: str, where: str) -> float:
    return float(_numbers(path, _child(path, element, tag, where).text, f"{where}/{tag}", 1)[0])


def read_bodies(path: Path) -> Body:
    """The single rigid link of a CASPR bodies file; multi-link models are refused."""
    path = Path(path)
    root = _parse(path, "bodies_system")
    links = root.find("links")
    if links is None:
        raise ConfigError(path, "bodies_system", "missing <links>")
    found = list(links)
    rigid = [link for link in found if link.tag == "link_rigid"]
    others = [link.tag for link in found if link.tag != "link_rigid"]
    if others:
        raise ConfigError(path, f"links/{others[0]}", "only <link_rigid> links can be imported")
    if len(rigid) != 1:
        raise ConfigError(path, "links", f"a single-link model is needed (one cable-driven platform), got "
                          f"{len(rigid)} <link_rigid> elements")
    link = rigid[0]
    where = f"link_rigid[name={link.get('name', '')!r}]"
    joint = _child(path, link, "joint", where)
    joint_type = joint.get("type", "")
    if joint_type not in JOINTS:
        raise ConfigError(path, f"{where}/joint", f"joint type {joint_type!r} has no cdpr motion pattern "
                          f"(importable: {', '.join(JOINTS)})")
    q_initial = _numbers(path, joint.get("q_initial"), f"{where}/joint@q_initial", JOINT_DOFS[joint_type])
    physical = _child(path, link, "physical", where)
    mass = _number(path, physical, "mass", f"{where}/physical")
    if not mass > 0:
        raise ConfigError(path, f"{where}/physical/mass", f"must be > 0 kg, got {mass}")
    com = _numbers(path, _child(path, physical, "com_location", f"{where}/physical").text,
                   f"{where}/physical/com_location", 3)
    inertia = _child(path, physical, "inertia", f"{where}/physical")
    reference = inertia.get("ref", "")
    if reference not in ("com", "joint"):
        raise ConfigError(path, f"{where}/physical/inertia@ref", f"must be 'com' or 'joint', got {reference!r}")
    entries = {k: _number(path, inertia, k, f"{where}/physical/inertia")
               for k in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")}
    tensor = np.array([[entries["Ixx"], entries["Ixy"], entries["Ixz"]],
                       [entries["Ixy"], entries["Iyy"], entries["Iyz"]],
                       [entries["Ixz"], entries["Iyz"], entries["Izz"]]])
    if reference == "joint":  # about the joint frame's origin: the parallel-axis theorem to the centre of mass
        tensor = tensor - mass * (float(com @ com) * np.eye(3) - np.outer(com, com))
    parent = _child(path, link, "parent", where)
    parent_num = _number(path, parent, "num", f"{where}/parent")
    if parent_num != 0:
        raise ConfigError(path, f"{where}/parent/num", f"the platform's parent must be the base (0), got {parent_num:g}")
    location = _numbers(path, _child(path, parent, "location", f"{where}/parent").text, f"{where}/parent/location", 3)
    return Body(link.get("name", ""), joint_type, q_initial, mass, com, tensor, reference, location)


def _cable_where(element: ET.Element, set_id: str) -> str:
    return f"cable_set[id={set_id!r}]/{element.tag}[name={element.get('name', '')!r}]"


def read_cables(path: Path, body: Body, cable_set: str | None = None) -> tuple[str, list[Cable], list[str]]:
    """(set id, cables, every set id) of a CASPR cables file; ``cable_set`` None: the file's
    ``default_cable_set``."""
    path = Path(path)
    root = _parse(path, "cables")
    sets = {s.get("id", ""): s for s in root.findall("cable_set")}
    names = list(sets)
    wanted = cable_set if cable_set is not None else root.get("default_cable_set")
    if wanted is None:
        raise ConfigError(path, "cables@default_cable_set", "missing (name a set with --cable-set: "
                          f"{', '.join(names) or 'the file has none'})")
    if wanted not in sets:
        raise ConfigError(path, f"cable_set[id={wanted!r}]",
                          f"no such cable set (the file has: {', '.join(names) or 'none'})")
    cables = []
    for element in sets[wanted]:
        if not isinstance(element.tag, str):
            continue
        where = _cable_where(element, wanted)
        if element.tag in UNSUPPORTED_CABLES:
            raise ConfigError(path, where, UNSUPPORTED_CABLES[element.tag])
        if element.tag not in DRIVEN_CABLES:
            raise ConfigError(path, where, f"unknown cable element <{element.tag}> (importable: {', '.join(DRIVEN_CABLES)})")
        cables.append(_read_cable(path, element, where, body))
    if not cables:
        raise ConfigError(path, f"cable_set[id={wanted!r}]", "has no cables")
    return wanted, cables, names


def _read_cable(path: Path, element: ET.Element, where: str, body: Body) -> Cable:
    reference = element.get("attachment_reference", "")
    if reference not in ("joint", "com"):
        raise ConfigError(path, f"{where}@attachment_reference", f"must be 'joint' or 'com', got {reference!r}")
    properties = _child(path, element, "properties", where)
    force_min = _number(path, properties, "force_min", f"{where}/properties")
    force_max = _number(path, properties, "force_max", f"{where}/properties")
    attachments = [a for a in _child(path, element, "attachments", where) if isinstance(a.tag, str)]
    if len(attachments) != 2:
        raise ConfigError(path, f"{where}/attachments", f"a cable from the base to the platform has 2 attachments, "
                          f"got {len(attachments)} (multi-segment cables are not importable)")
    base, platform, pulley = None, None, None
    for a in attachments:
        here = f"{where}/attachments/{a.tag}"
        if a.tag == "base_rotating_pulley":
            point = _numbers(path, _child(path, a, "fixed_location", here).text, f"{here}/fixed_location", 3)
            radius = _number(path, a, "pulley_radius", here)
            axis = _numbers(path, _child(path, a, "cable_entry_vector", here).text, f"{here}/cable_entry_vector", 3)
            if not radius > 0:
                raise ConfigError(path, f"{here}/pulley_radius", f"must be > 0 m, got {radius}")
            if np.linalg.norm(axis) == 0:
                raise ConfigError(path, f"{here}/cable_entry_vector", "must not be zero")
            if base is not None:
                raise ConfigError(path, here, "a second base attachment")
            base, pulley = point, Pulley(radius, axis / np.linalg.norm(axis))
        elif a.tag == "attachment":
            link = _number(path, a, "link", here)
            location = _numbers(path, _child(path, a, "location", here).text, f"{here}/location", 3)
            if link == 0:
                if base is not None:
                    raise ConfigError(path, here, "a second base attachment (link 0)")
                base = location
            elif link == 1:
                if platform is not None:
                    raise ConfigError(path, here, "a second platform attachment (link 1)")
                platform = location + body.com if reference == "com" else location
            else:
                raise ConfigError(path, f"{here}/link", f"must be 0 (base) or 1 (the platform), got {link:g}")
        else:
            raise ConfigError(path, here, f"unknown attachment <{a.tag}> (importable: attachment, base_rotating_pulley)")
    if base is None or platform is None:
        raise ConfigError(path, f"{where}/attachments",
                          "needs one base attachment (link 0) and one on the platform (link 1)")
    return Cable(element.get("name", ""), element.tag, base, platform, force_min, force_max, reference, pulley)


def read_model(bodies: Path, cables: Path, cable_set: str | None = None) -> CasprModel:
    """Read a CASPR model's two files (one-line ConfigError naming the file and element)."""
    body = read_bodies(Path(bodies))
    set_id, cable_list, names = read_cables(Path(cables), body, cable_set)
    return CasprModel(Path(bodies), Path(cables), body, set_id, cable_list, names)


# --- the conversion -----------------------------------------------------------------------

def euler_xyz(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """CASPR's SPATIAL_EULER_XYZ rotation R = R_x(α) R_y(β) R_z(γ)."""
    ca, sa, cb, sb, cg, sg = (math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta),
                              math.cos(gamma), math.sin(gamma))
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]])
    return rx @ ry @ rz


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """θ with exp([θ]×) = R (|θ| ≤ π)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rotation).as_rotvec()


@dataclass
class Converted:
    """A converted model: the robot file's tables (plain values) and the notes on what was
    filled in or changed, each one line (they become the file's comments)."""

    name: str
    motion: str
    plane: str | None
    platform: dict
    cables: list[dict]
    tension: dict
    drive: dict
    cable: dict
    notes: list[str]
    description: str
    suspended: bool = False
    internal_step: float | None = None
    cable_set: str = ""


def default_name(bodies: Path) -> str:
    """``CoGiRo_bodies.xml`` → ``cogiro``: the file's stem without ``_bodies``, lower case,
    other characters as ``_``."""
    stem = re.sub(r"_bodies$", "", Path(bodies).stem, flags=re.IGNORECASE)
    name = re.sub(r"[^A-Za-z0-9_-]", "_", stem).lower().strip("_") or "caspr_robot"
    return name if re.match(r"[A-Za-z_]", name) else f"caspr_{name}"[:64]


def _g(value: float) -> float:
    """A float as a file shows it: -0.0 as 0.0."""
    return float(value) + 0.0


def convert(model: CasprModel, name: str, source: str = "") -> Converted:
    """Map a read CASPR model onto the generic CDPR robot file (``docs/families/cdpr.md``, section 8):

    - the link's joint frame is the platform frame {P} (P its origin); the base frame is the
      world frame; P = parent location + the joint's translation;
    - SPATIAL_EULER_XYZ → ``spatial`` (home: q_initial's position, its Euler XYZ angles as a
      rotation vector); T_XYZ → ``translational`` (CASPR's joint holds the rotation, here the
      cables must); PLANAR_XY → ``planar`` horizontal (CASPR's gravity −z is normal to it);
      PLANAR_XZ / PLANAR_YZ → ``planar`` vertical with (X, Y) = (x, z) / (y, z);
    - base points → ``exit`` (eyelets); a ``base_rotating_pulley`` → ``exit`` = its fixed
      point, ``pulley.axis`` = its cable entry vector, ``pulley.radius``;
    - body points → ``attachment`` from P (``attachment_reference = "com"``: + com_location);
    - mass, com_location → ``centre_of_mass``, the inertia about the centre of mass
      (``ref = "joint"``: moved by the parallel-axis theorem);
    - force_min / force_max → ``[tension]`` (the pair most cables have) and, for a cable with
      others, its own ``t_min`` / ``t_max`` in ``[[cables]]``;
    - ``[drive]``, ``[cable]``, ``[plant] internal_step``: defaults (module constants) scaled by
      the smallest force_max and checked against the robot's stiffness at home (:func:`plant_step`).
    """
    body = model.body
    motion, plane, rows = JOINTS[body.joint]
    m = np.array(rows, dtype=float)
    notes: list[str] = []
    q0 = body.q_initial
    platform: dict = {"motion": motion}
    if plane:
        platform["plane"] = plane
    if motion == "planar":
        sign = float((m @ np.array(PLANAR_AXIS[body.joint], dtype=float))[2])
        translation = np.zeros(3)
        translation[[i for i, v in enumerate(np.abs(m[:2]).sum(axis=0)) if v]] = q0[:2]
        p0 = m @ (body.parent_location + translation)
        home = [_g(p0[0]), _g(p0[1]), _g(sign * q0[2])]
        com = m @ body.com
        inertia_plane = float((m @ body.inertia_com @ m.T)[2, 2])
        platform.update(mass=body.mass, centre_of_mass=[_g(com[0]), _g(com[1])], inertia=[_g(inertia_plane)],
                        gravity=CASPR_GRAVITY)
        if sign < 0:
            notes.append(f"{body.joint}: our φ = −θ (CASPR turns about +y; our Z = −y)")
        normal_offsets = [float((m @ c.exit)[2] - (m @ (body.parent_location + c.attachment))[2]) for c in model.cables]
        if abs(com[2]) > 0:
            notes.append(f"the centre of mass's out-of-plane offset {com[2]:g} m is dropped (no effect on planar motion)")
        if any(abs(d) > 1e-12 for d in normal_offsets):
            notes.append("out-of-plane offsets between exits and attachments dropped ("
                         + ", ".join(f"{d:g}" for d in normal_offsets) + " m): CASPR's lengths include them")
    else:
        if motion == "spatial":
            p0 = body.parent_location + q0[:3]
            theta = rotation_vector(euler_xyz(*q0[3:]))
            home = [_g(v) for v in (*p0, *theta)]
        else:
            home = [_g(v) for v in body.parent_location + q0]
        i = body.inertia_com
        platform.update(mass=body.mass, centre_of_mass=[_g(v) for v in body.com],
                        inertia=[_g(i[0, 0]), _g(i[1, 1]), _g(i[2, 2]), _g(i[0, 1]), _g(i[0, 2]), _g(i[1, 2])],
                        gravity=CASPR_GRAVITY)
        if motion == "translational":
            notes.append("T_XYZ: CASPR's joint holds the rotation; here the cables must (the plant stays 6-DOF)")
    platform["home"] = home
    if np.any(body.parent_location != 0):
        where = ", ".join(f"{v:g}" for v in body.parent_location)
        notes.append(f"the joint's parent location [{where}] m is added to P (our pose is "
                     "P in the base frame, CASPR's q is relative to that location)")
    if body.inertia_reference == "joint":
        notes.append("inertia given about the joint frame (ref = 'joint'): moved to the centre of mass")
    dim = 2 if motion == "planar" else 3
    cables = []
    for c in model.cables:
        exit_point = (m @ c.exit)[:dim] if motion == "planar" else c.exit
        attachment = (m @ c.attachment)[:dim] if motion == "planar" else c.attachment
        entry: dict = {"exit": [_g(v) for v in exit_point], "attachment": [_g(v) for v in attachment],
                       "name": c.name}
        if c.pulley is not None:
            axis = (m @ c.pulley.axis)[:dim] if motion == "planar" else c.pulley.axis
            entry["pulley"] = {"axis": [_g(v) for v in axis], "radius": c.pulley.radius}
        cables.append(entry)
    _split_coincident_exits(cables, platform, notes)
    if any(c.reference == "com" for c in model.cables):
        notes.append("attachments given from the centre of mass (attachment_reference = 'com'): com_location added")
    if any(c.kind == "cable_linear_spring" for c in model.cables):
        notes.append("cable_linear_spring: its spring constant K is not carried over ([cable] below is the default)")
    where = f"cable_set[id={model.cable_set!r}]"
    for k, c in enumerate(model.cables, start=1):
        if c.force_min < 0:
            raise ConfigError(model.cables_path, where, f"cable {k}: force_min {c.force_min:g} N is negative")
        if not c.force_max > 0 or c.force_min > c.force_max:
            raise ConfigError(model.cables_path, where,
                              f"cable {k}: force_min {c.force_min:g} N and force_max {c.force_max:g} N are no bounds")
    # [tension]: the bounds most cables have; a cable with others keeps its own in [[cables]]
    t_min = Counter(c.force_min for c in model.cables).most_common(1)[0][0]
    t_max = Counter(c.force_max for c in model.cables).most_common(1)[0][0]
    for entry, c in zip(cables, model.cables):
        if c.force_min != t_min:
            entry["t_min"] = c.force_min
        if c.force_max != t_max:
            entry["t_max"] = c.force_max
    tightest = min(c.force_max for c in model.cables)
    if any("t_min" in entry or "t_max" in entry for entry in cables):
        notes.append(f"per-cable bounds differ: [tension] holds the most common pair ({t_min:g}, {t_max:g} N), "
                     f"[[cables]] the others; [drive] and [cable] are scaled by the smallest force_max, {tightest:g} N")
    k_t = DEFAULT_DRUM_RADIUS / DEFAULT_GEAR_RATIO
    drive = {"drum_radius": DEFAULT_DRUM_RADIUS, "gear_ratio": DEFAULT_GEAR_RATIO,
             "motor_inertia": DEFAULT_MOTOR_INERTIA, "motor_damping": DEFAULT_MOTOR_DAMPING,
             "motor_torque_max": float(f"{TORQUE_MARGIN * tightest * k_t:.3g}")}
    cable = {"axial_stiffness": float(f"{tightest / STRAIN_AT_T_MAX:.3g}"), "damping_time": DEFAULT_DAMPING_TIME}
    stem = re.sub(r"_bodies$", "", model.bodies_path.stem, flags=re.IGNORECASE).replace("_", " ")
    title = (body.name if body.name.lower().startswith(stem.lower()) else f"{stem} ({body.name})") if body.name else stem
    description = (f"{title} from CASPR ({model.bodies_path.name}, {model.cables_path.name}, "
                   f"cable set {model.cable_set!r}{', ' + source if source else ''}): {len(cables)} cables, {motion}")
    return Converted(name, motion, plane, platform, cables, {"t_min": t_min, "t_max": t_max}, drive, cable, notes,
                     description, cable_set=model.cable_set)


def _home_points(cables: list[dict], platform: dict) -> np.ndarray:
    """The attachments' positions at the home pose (our world frame, 2 or 3 coordinates)."""
    home = np.array(platform["home"], dtype=float)
    b = np.array([c["attachment"] for c in cables], dtype=float)
    if platform["motion"] == "planar":
        c, s = math.cos(home[2]), math.sin(home[2])
        return home[:2] + b @ np.array([[c, -s], [s, c]]).T
    if platform["motion"] == "spatial":
        from scipy.spatial.transform import Rotation

        return home[:3] + b @ Rotation.from_rotvec(home[3:]).as_matrix().T
    return home + b


def _split_coincident_exits(cables: list[dict], platform: dict, notes: list[str]) -> None:
    """Spread groups of coincident exits :data:`SPLIT_EXITS` apart (in place), centred on the
    shared point, along the direction from the group's first cable's attachment to its last's
    at home (any axis if those coincide too); noted."""
    exits = np.array([c["exit"] for c in cables], dtype=float)
    points = _home_points(cables, platform)
    done: set[int] = set()
    for i in range(len(cables)):
        group = [j for j in range(i, len(cables)) if j not in done and np.linalg.norm(exits[j] - exits[i]) < COINCIDENT]
        if len(group) < 2:
            continue
        done.update(group)
        direction = points[group[-1]] - points[group[0]]
        if np.linalg.norm(direction) < COINCIDENT:
            direction = np.eye(exits.shape[1])[0]
        direction = direction / np.linalg.norm(direction)
        for k, j in enumerate(group):
            offset = (k - (len(group) - 1) / 2) * SPLIT_EXITS * direction
            cables[j]["exit"] = [_g(v) for v in exits[j] + offset]
        notes.append(f"cables {', '.join(str(j + 1) for j in group)} leave from one point "
                     f"[{', '.join(f'{v:g}' for v in exits[i])}] m: "
                     f"spread {SPLIT_EXITS * 1e3:g} mm apart along their attachments' direction (a robot file needs "
                     "distinct exits)")


# --- the robot file -------------------------------------------------------------------------

def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(value)


def _line(text: str) -> str:
    return " ".join(str(text).split())


def robot_file_text(converted: Converted, header: list[str]) -> str:
    """The robot file: ``header`` lines (the source) and the notes as comments, then the tables."""
    c = converted
    out = [f"# {_line(h)}" for h in header]
    out += ["#", "# What CASPR does not describe is filled in by the converter's defaults",
            "# (docs/families/cdpr.md, section 8):",
            "#   [drive] drum radius, gear ratio, motor inertia and damping: the converter's defaults; the",
            f"#   torque limit holds {TORQUE_MARGIN:g} x t_max through the drum; [cable] EA strains the cable "
            f"{100 * STRAIN_AT_T_MAX:g} % at t_max;",
            "#   [plant] internal_step from the stiffness at home. [tension] is CASPR's force_min/force_max."]
    if c.suspended:
        out.append("#   suspended = true: the cables cannot hold every wrench at home, gravity keeps them taut "
                   "(the static load is held within [tension])")
    out += [f"# Note: {_line(n)}" for n in c.notes]
    out += ["", "[robot]", f"name = {_toml_value(c.name)}", 'model = "cdpr"',
            f"description = {_toml_value(_line(c.description))}", "", "[platform]"]
    units = {"mass": "kg", "centre_of_mass": "m, from P (platform frame)",
             "inertia": "kg m^2 about the centre of mass" + (": Ixx Iyy Izz Ixy Ixz Iyz" if c.motion != "planar"
                                                             else ": Izz"),
             "gravity": "m/s^2", "home": "the controller's home pose"}
    for key, value in c.platform.items():
        comment = f"  # {units[key]}" if key in units else ""
        out.append(f"{key} = {_toml_value(value)}{comment}")
    if c.suspended:
        out.append("suspended = true")
    for cable in c.cables:
        out += ["", f"[[cables]]  # CASPR {cable['name']!r}" if cable["name"] else "[[cables]]",
                f"exit = {_toml_value(cable['exit'])}", f"attachment = {_toml_value(cable['attachment'])}"]
        if "pulley" in cable:
            out.append(f"pulley = {_toml_value(cable['pulley'])}")
        out += [f"{key} = {_toml_value(cable[key])}  # N, CASPR's force_{key[2:]} of this cable"
                for key in ("t_min", "t_max") if key in cable]
    if c.internal_step is not None:
        out += ["", "[plant]", f"internal_step = {_toml_value(c.internal_step)}  # s (from the stiffness at home)"]
    out += ["", "[tension]  # N, CASPR's force_min / force_max"] + [f"{k} = {_toml_value(v)}" for k, v in c.tension.items()]
    out += ["", "[drive]  # the converter's defaults"] + [f"{k} = {_toml_value(v)}" for k, v in c.drive.items()]
    out += ["", "[cable]  # the converter's defaults"] + [f"{k} = {_toml_value(v)}" for k, v in c.cable.items()]
    return "\n".join(out) + "\n"


# --- checks at home through the registry ------------------------------------------------------

def _tangent_stiffness(robot, q: np.ndarray, tension: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """K = −∂(A(q) t)/∂q at fixed tensions (the platform's geometric stiffness; rows: A's
    generalised coordinates, here n_dof of them)."""
    n = q.size
    k = np.empty((n, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = h
        forward, backward = robot.structure_matrix(q + dq) @ tension, robot.structure_matrix(q - dq) @ tension
        k[:, j] = -(forward[:n] - backward[:n]) / (2 * h)
    return 0.5 * (k + k.T)


def _largest_frequency(stiffness: np.ndarray, mass: np.ndarray) -> float:
    values = np.linalg.eigvals(np.linalg.solve(mass, stiffness))
    return math.sqrt(max(0.0, float(np.max(np.abs(values.real)))))


def plant_step(robot, tension: np.ndarray) -> tuple[float, float, float]:
    """(internal_step, ω_elastic, ω_geometric) at the home pose: ω_elastic from Jᵀ diag(EA/L) J
    and the mass matrix, and the motor-drum-cable mode (EA/L_min) k_t²/J_m; ω_geometric from the
    tangent stiffness of the platform under the home tensions (rigid cables). The internal step
    is the largest of :data:`STEP_LADDER` keeping both ω h below their limits."""
    q = np.asarray(robot.home_pose, dtype=float)
    n = q.size
    zero = np.zeros(n)
    base = robot.inverse_dynamics(q, zero, zero)[:n]
    mass = np.column_stack([robot.inverse_dynamics(q, zero, np.eye(n)[j])[:n] - base for j in range(n)])
    lengths = robot.cable_lengths(q)
    jac = robot.cable_jacobian(q)
    ea = robot.cable.axial_stiffness
    elastic = _largest_frequency(jac.T @ np.diag(ea / lengths) @ jac, mass)
    drive = robot.drive
    k_t = drive.drum_radius / drive.gear_ratio
    elastic = max(elastic, math.sqrt(ea / lengths.min() * k_t**2 / drive.motor_inertia))
    geometric = _largest_frequency(_tangent_stiffness(robot, q, tension), mass)
    for step in STEP_LADDER:
        if elastic * step <= ELASTIC_OMEGA_H and geometric * step <= GEOMETRIC_OMEGA_H:
            return step, elastic, geometric
    return STEP_LADDER[-1], elastic, geometric


def home_checks(robot) -> dict:
    """At the home pose: force closure of A (None or the reason), the static load (gravity)
    held within [tension] (None or the reason), the tensions holding it (least squares lifted
    to t_min, or the LP's), for the report and the plant step."""
    from plant_models.cable.closure import force_closure, holds_static_wrench

    q = np.asarray(robot.home_pose, dtype=float)
    a = robot.structure_matrix(q)
    load = robot.inverse_dynamics(q, np.zeros(q.size), np.zeros(q.size))
    closure = force_closure(a)
    low, high = robot.tension_bounds()
    static = holds_static_wrench(a, load, low, high)
    tension = None
    if static is None:
        from scipy.optimize import linprog

        result = linprog(np.ones(a.shape[1]), A_eq=a, b_eq=load, bounds=np.column_stack((low, high)), method="highs")
        if result.status == 0:
            tension = result.x
    if tension is None:
        tension = np.maximum(low, 1e-3 * high)
    return {"force_closure": closure, "static": static, "tension": tension}


def _load(text: str, name: str, blame: Path):
    """The controller-side model of a robot-file text (through the registries); a refusal is a
    ConfigError naming ``blame`` (the CASPR file) and the robot-file key."""
    from cdrm_cosim.family import families, family_of
    from plant_models.robot_files import load_robot_file

    families()
    with tempfile.TemporaryDirectory(prefix="caspr-import-") as folder:
        path = Path(folder) / f"{name}.toml"
        path.write_text(text, encoding="utf-8")
        try:  # not load_model: its cache would keep the temporary file's model
            robot_file = load_robot_file(path)
            return family_of(robot_file.family).model(robot_file.params, robot_file.path)
        except ConfigError as err:
            raise ConfigError(blame, "", f"the converted robot file is refused: {err.key}: {err.reason}") from None


@dataclass
class ImportResult:
    converted: Converted
    text: str
    checks: dict
    frequencies: tuple[float, float]


def import_caspr(bodies: Path, cables: Path, name: str | None = None, cable_set: str | None = None,
                 source: str = "", header: list[str] | None = None) -> ImportResult:
    """Read, convert and check a CASPR model; the robot file's text (not written).

    Fully constrained (force closure at home) → an ordinary robot; otherwise, when gravity
    at home is held within [tension] → ``suspended = true``; otherwise a one-line error."""
    model = read_model(bodies, cables, cable_set)
    name = name or default_name(Path(bodies))
    converted = convert(model, name, source)
    header = list(header or [])
    # a draft: suspended (when the motion has gravity in it) so that the family's rank check
    # does not decide first; the checks below decide
    converted.suspended = not (converted.motion == "planar" and converted.plane == "horizontal")
    robot = _load(robot_file_text(converted, header), name, model.cables_path)
    checks = home_checks(robot)
    if checks["force_closure"] is None:
        converted.suspended = False
        if checks["static"] is not None:
            converted.notes.append(f"force-closed at home, but its weight there is not held within [tension]: "
                                   f"{checks['static']}")
    elif checks["static"] is None and converted.suspended:
        pass
    else:
        reason = checks["static"] if converted.suspended else checks["force_closure"]
        raise ConfigError(model.cables_path, f"cable_set[id={model.cable_set!r}]",
                          f"the cables cannot hold the platform at its home pose {robot.home_pose.tolist()}: {reason}")
    step, elastic, geometric = plant_step(robot, checks["tension"])
    converted.internal_step = step
    converted.notes.append(f"internal_step {step:g} s: at home omega_elastic = {elastic:.3g} rad/s, "
                           f"omega_geometric = {geometric:.3g} rad/s (omega h <= {ELASTIC_OMEGA_H:g} and "
                           f"{GEOMETRIC_OMEGA_H:g})")
    if converted.suspended:
        converted.notes.append(f"not force-closed at home ({checks['force_closure']})")
    text = robot_file_text(converted, header)
    robot = _load(text, name, model.cables_path)  # the final file, refused by its family if anything is wrong
    return ImportResult(converted, text, checks, (elastic, geometric))
