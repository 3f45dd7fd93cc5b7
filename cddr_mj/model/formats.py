"""The field's robot files as they are: CASPR's single-body models (a `*_bodies.xml` and
`*_cables.xml` pair) and WireX's robot files (`*.wcrfx`), read into a robot file's table
(robot._from_dict) with every field of theirs that has no place in ours listed in
`unmapped`; `to_toml` writes that table as our TOML.

Frames. CASPR: the pose is the joint frame's (its `q`: x, y[, z] and, for
SPATIAL_EULER_XYZ, the angles a, b, c of R = Rx(a) Ry(b) Rz(c), which become our rotation
vector); a link-1 attachment is in the joint frame, or (`attachment_reference="com"`) at the
centre of mass plus its location; the centre of mass is `com_location`; the inertia is about
the centre of mass (`ref="com"`); gravity is CASPR's −9.81 m/s² along the world's −z (out of
the plane of a planar robot). WireX: the platform frame is the pose's; `base` is the anchor,
`platform` the attachment, `centerofgravity` the centre of mass; WireLib reads its inertia
tensor only when all nine entries are given, else it keeps its default diag(2, 3, 4) kg m²,
and so does this reader; the drive is the chain's winch (motor inertia, gear, drum radius,
friction); the file's cable (WireLib's weight kg/m, elasticity E and radius r) is the [cable]
table, density and EA = E π r², with sag = false (runs keep massless cables unless
--cable-density is given).

Caster pulleys (model.pulleys). CASPR's `base_rotating_pulley` (its cable set
`with_rotating_pulleys` on CAROCA): `fixed_location` is the anchor, `cable_entry_vector` the
swivel axis, `pulley_radius` the radius. WireX: a `base` with a `radius` is a pulley of that
radius at the base point, turning about the base frame's z axis (a13, a23, a33), as WireLib's
pulley model (CKinematics::doInverseKinematicsPulleyEx) reads it; on planar robots the radii
are listed in `unmapped`. Refused, each in one line that says why: several links, several
pulleys on a cable (more than two attachments), cables on link 0 alone, springs or muscles as
cables, and joints we do not model (spherical, a plane other than x-y)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from cddr_mj.core.errors import ConfigError
from cddr_mj.model.rotations import euler_xyz_matrix, matrix_to_rotvec

GRAVITY = 9.81
CASPR_JOINTS = {"P_XY": "planar_point", "PLANAR_XY": "planar_rigid", "SPATIAL_EULER_XYZ": "spatial_rigid",
                "T_XYZ": "spatial_point", "TRANSLATIONAL_XYZ": "spatial_point"}
WIREX_MOTIONS = {"3R3T": "spatial_rigid", "1R2T": "planar_rigid", "2T": "planar_point", "3T": "spatial_point"}


def _floats(text: str | None, what: str, where: str, n: int | None = None) -> list[float]:
    try:
        vals = [float(v) for v in (text or "").split()]
    except ValueError:
        raise ConfigError(f"{where}: {what} must be numbers, got {text!r}") from None
    if n is not None and len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"{where}: {what} must be {n} finite numbers, got {text!r}")
    return vals


def _parse(path: Path, what: str) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ConfigError(f"{what} {path}: cannot be read as XML ({exc})") from None


def euler_xyz_to_rotvec(a: float, b: float, c: float) -> list[float]:
    """Our rotation vector of CASPR's SPATIAL_EULER_XYZ angles, R = Rx(a) Ry(b) Rz(c)."""
    return [float(x) for x in matrix_to_rotvec(euler_xyz_matrix([a, b, c]))]


# --- CASPR ---------------------------------------------------------------------------------------
def caspr_files(spec: str) -> tuple[Path, Path, str | None]:
    """(bodies, cables, cable set or None) of `PATH[#SET]`: a model folder, or either file of
    its pair."""
    path, _, cable_set = spec.partition("#")
    p = Path(path)
    if p.is_dir():
        bodies = sorted(p.glob("*_bodies.xml"))
        cables = sorted(p.glob("*_cables.xml"))
        if len(bodies) != 1 or len(cables) != 1:
            raise ConfigError(f"caspr:{path}: a CASPR model folder holds one *_bodies.xml and one *_cables.xml "
                              f"(found {len(bodies)} and {len(cables)})")
        return bodies[0], cables[0], cable_set or None
    if p.name.endswith("_bodies.xml"):
        return p, p.with_name(p.name[: -len("_bodies.xml")] + "_cables.xml"), cable_set or None
    if p.name.endswith("_cables.xml"):
        return p.with_name(p.name[: -len("_cables.xml")] + "_bodies.xml"), p, cable_set or None
    raise ConfigError(f"caspr:{path}: give a CASPR model folder or its NAME_bodies.xml / NAME_cables.xml")


def read_caspr(spec: str) -> dict:
    """A robot file's table of a CASPR single-body model (`PATH[#CABLE_SET]`)."""
    bodies_path, cables_path, cable_set = caspr_files(spec)
    for f in (bodies_path, cables_path):
        if not f.is_file():
            raise ConfigError(f"caspr:{spec}: no such file {f}")
    where = f"caspr:{bodies_path.parent}"
    unmapped: list[str] = []
    root = _parse(bodies_path, "CASPR bodies file")
    links = root.findall(".//link_rigid")
    if len(links) != 1:
        raise ConfigError(f"{where}: {len(links)} links; only single-body models (one link_rigid) are mapped")
    link = links[0]
    joint = link.find("joint")
    jtype = joint.get("type") if joint is not None else None
    if jtype not in CASPR_JOINTS:
        raise ConfigError(f"{where}: joint type {jtype!r} is not modelled (mapped: {', '.join(CASPR_JOINTS)}; "
                          "planar robots move in the x-y plane, and a spherical joint has no translation)")
    motion = CASPR_JOINTS[jtype]
    phys = link.find("physical")
    mass = _floats(phys.findtext("mass"), "mass", where, 1)[0]
    com = _floats(phys.findtext("com_location"), "com_location", where, 3)
    end = _floats(phys.findtext("end_location"), "end_location", where, 3)
    if any(end):
        unmapped.append(f"end_location {end} (an end effector point; not modelled)")
    parent = link.find("parent")
    loc = _floats(parent.findtext("location"), "parent location", where, 3) if parent is not None else [0, 0, 0]
    if any(loc):
        raise ConfigError(f"{where}: the joint sits at {loc} in link 0; only joints at the world origin are mapped")
    inertia_el = phys.find("inertia")
    I = {k: float(inertia_el.findtext(k) or 0.0) for k in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")}
    if inertia_el.get("ref", "com") != "com":
        raise ConfigError(f"{where}: inertia ref={inertia_el.get('ref')!r}; only inertia about the centre of mass is "
                          "mapped")
    q0 = _floats(joint.get("q_initial"), "q_initial", where)
    qmin, qmax = _floats(joint.get("q_min"), "q_min", where), _floats(joint.get("q_max"), "q_max", where)
    planar = motion.startswith("planar")
    npos = 2 if planar else 3
    d: dict = {"name": bodies_path.name[: -len("_bodies.xml")], "motion": motion, "mass": mass}
    if motion.endswith("rigid"):
        if planar:
            d["inertia"] = [I["Izz"]]
            if any(I[k] for k in ("Ixy", "Ixz", "Iyz")) or I["Ixx"] or I["Iyy"]:
                unmapped.append("Ixx, Iyy and the products of inertia (a planar body turns about z alone)")
            if com[2]:
                unmapped.append(f"com_location z {com[2]} (out of the plane)")
            d["com"] = com[:2]
        else:
            d["inertia"] = [I["Ixx"], I["Iyy"], I["Izz"]] + (
                [I["Ixy"], I["Ixz"], I["Iyz"]] if any(I[k] for k in ("Ixy", "Ixz", "Iyz")) else [])
            d["com"] = com
    elif any(com):
        unmapped.append(f"com_location {com} (a point mass)")
    if not planar:
        d["gravity"] = [0.0, 0.0, -GRAVITY]
    home = q0[:npos]
    if motion == "spatial_rigid":
        home = home + euler_xyz_to_rotvec(*q0[3:6])
    elif motion == "planar_rigid":
        home = home + [q0[2]]
    d["home"] = home
    d["bounds"] = [qmin[:npos], qmax[:npos]]
    # the cables
    croot = _parse(cables_path, "CASPR cables file")
    sets = {s.get("id"): s for s in croot.findall("cable_set")}
    chosen = cable_set or croot.get("default_cable_set")
    if chosen not in sets:
        raise ConfigError(f"{where}: no cable set {chosen!r} (sets: {', '.join(sets)})")
    cables, fmin, fmax = [], [], []
    for c in sets[chosen]:
        if c.tag != "cable_ideal":
            raise ConfigError(f"{where}: cable set {chosen!r} has a {c.tag} ({c.get('name')}): springs, muscles and "
                              "pulleys are not cables this project models")
        atts = c.findall("attachments/attachment")
        pulley = c.find("attachments/base_rotating_pulley")
        if pulley is not None and len(atts) == 1:  # CASPR's caster pulley: its fixed point is the anchor
            if len(c.findall("attachments/base_rotating_pulley")) != 1:
                raise ConfigError(f"{where}: cable {c.get('name')!r} runs over several pulleys: one is modelled")
            atts = [pulley] + atts
        if len(atts) != 2:
            raise ConfigError(f"{where}: cable {c.get('name')!r} has {len(atts)} attachments: pulleys between two "
                              "attachments are not modelled (a base_rotating_pulley and one attachment are)")
        by_link = {(0 if a.tag == "base_rotating_pulley" else int(a.findtext("link"))):
                   _floats(a.findtext("fixed_location" if a.tag == "base_rotating_pulley" else "location"),
                           "attachment location", where, 3) for a in atts}
        if set(by_link) != {0, 1}:
            raise ConfigError(f"{where}: cable {c.get('name')!r} runs between links {sorted(by_link)}; a cable goes "
                              "from link 0 (the frame) to link 1 (the platform)")
        b = by_link[1]
        if c.get("attachment_reference", "joint") == "com":
            b = [bi + ci for bi, ci in zip(b, com)]
        cab = {"anchor": by_link[0]}
        if motion.endswith("rigid"):
            cab["attachment"] = b
        elif any(b):
            raise ConfigError(f"{where}: cable {c.get('name')!r} attaches off the point mass")
        if pulley is not None:  # fixed_location, cable_entry_vector (the swivel axis), pulley_radius
            cab["pulley"] = {"radius": _floats(pulley.findtext("pulley_radius"), "pulley_radius", where, 1)[0],
                             "axis": _floats(pulley.findtext("cable_entry_vector"), "cable_entry_vector", where, 3)}
        cables.append(cab)
        fmin.append(float(c.findtext("properties/force_min") or 0.0))
        fmax.append(float(c.findtext("properties/force_max") or 0.0))
    if len(set(fmin)) > 1 or len(set(fmax)) > 1:
        unmapped.append(f"per-cable force limits {fmin} .. {fmax} (one band for all: the tightest)")
    d["t_min"], d["t_max"] = max(fmin), min(fmax)
    d["cables"] = cables
    d["source"] = f"CASPR {bodies_path.parent.name} ({bodies_path.name}, {cables_path.name}, cable set {chosen})"
    if unmapped:
        d["unmapped"] = unmapped
    return d


# --- WireX ---------------------------------------------------------------------------------------
def read_wirex(path: str) -> dict:
    """A robot file's table of a WireX robot file (.wcrfx)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"wirex:{path}: no such file")
    where = f"wirex:{path}"
    root = _parse(p, "WireX robot file")
    robot = root.find("robot")
    if robot is None:
        raise ConfigError(f"{where}: no <robot> element")
    pattern = robot.get("motionpattern")
    if pattern not in WIREX_MOTIONS:
        raise ConfigError(f"{where}: motion pattern {pattern!r} is not modelled (mapped: {', '.join(WIREX_MOTIONS)})")
    motion = WIREX_MOTIONS[pattern]
    planar = motion.startswith("planar")
    unmapped: list[str] = []
    plat = robot.find("platform")
    mass = float(plat.get("mass")) if plat is not None and plat.get("mass") else 25.0  # WireLib's default
    d: dict = {"name": p.stem, "motion": motion, "mass": mass}
    it = plat.find("inertiatensor") if plat is not None else None
    keys = ("Ixx", "Iyx", "Izx", "Ixy", "Iyy", "Izy", "Ixz", "Iyz", "Izz")
    if it is not None and all(it.get(k) is not None for k in keys):
        I = {k: float(it.get(k)) for k in keys}
    else:  # WireLib keeps its default unless all nine are given
        I = {"Ixx": 2.0, "Iyy": 3.0, "Izz": 4.0, "Ixy": 0.0, "Ixz": 0.0, "Iyz": 0.0}
        if it is not None and it.attrib:
            unmapped.append(f"inertiatensor {dict(it.attrib)} (incomplete: WireLib uses its default diag(2, 3, 4))")
    cog = plat.find("centerofgravity") if plat is not None else None
    com = [float(cog.get(k, 0.0)) for k in "xyz"] if cog is not None else [0.0, 1.0, 0.2]
    if motion.endswith("rigid"):
        if planar:
            d["inertia"] = [I["Izz"]]
            d["com"] = com[:2]
        else:
            prod = [I["Ixy"], I["Ixz"], I["Iyz"]]
            d["inertia"] = [I["Ixx"], I["Iyy"], I["Izz"]] + (prod if any(prod) else [])
            d["com"] = com
    if not planar:
        d["gravity"] = [0.0, 0.0, -GRAVITY]
    winches = {w.get("name"): w for w in root.findall("winch")}
    cables, kinds, radii = [], set(), set()
    for ch in robot.findall("geometry/chain"):
        base, pl = ch.find("base"), ch.find("platform")
        if base is None or pl is None:
            raise ConfigError(f"{where}: chain {ch.get('id')} lacks its base or platform point")
        a = [float(base.get(k, 0.0)) for k in "xyz"]
        b = [float(pl.get(k, 0.0)) for k in "xyz"]
        cab = {"anchor": a[:2] + [0.0] if planar else a}
        if motion.endswith("rigid"):
            cab["attachment"] = b
        rp = float(base.get("radius", 0.0))
        if rp > 0 and not planar:  # WireLib's pulley model: the base point, the base frame's z axis the swivel's
            cab["pulley"] = {"radius": rp, "axis": [float(base.get(k, d)) for k, d in
                                                    (("a13", 0.0), ("a23", 0.0), ("a33", 1.0))]}
        elif rp > 0:
            radii.add(rp)
        cables.append(cab)
        kinds.add(ch.get("winchtype"))
    d["cables"] = cables
    if radii:
        unmapped.append(f"base pulley radii {sorted(radii)} (caster pulleys are modelled on spatial robots)")
    wc = root.find("cable")  # WireLib's CCableParameter: minimum_load N, weight kg/m, E_wire Pa, r_cable m
    if len(kinds) == 1 and next(iter(kinds)) in winches:
        w = winches[next(iter(kinds))]
        cable, motor, drum = w.find("cable"), w.find("motor"), w.find("drum")
        if cable is not None and float(cable.get("f_max", 0.0)) > 0:
            d["t_max"] = float(cable.get("f_max"))
        d["t_min"] = float(wc.get("minimum_load", 0.0)) if wc is not None else 0.0
        if motor is not None and drum is not None and float(drum.get("r_drum", 0.0)) > 0 and float(
                motor.get("inertia", 0.0)) > 0:
            d["winch"] = {"inertia": float(motor.get("inertia")), "gear": float(motor.get("gear_ratio", 1.0)) or 1.0,
                          "radius": float(drum.get("r_drum")), "viscous": float(drum.get("dfriction", 0.0)),
                          "coulomb": float(drum.get("sfriction", 0.0))}
    else:
        unmapped.append(f"winch types {sorted(map(str, kinds))} (none, or not one for every chain)")
    if wc is not None and all(float(wc.get(k, 0.0)) > 0 for k in ("weight", "elasticity", "radius")):
        # the cables' data, kept massless in runs unless --cable-density is given (sag = false)
        d["cable"] = {"density": float(wc.get("weight")),
                      "ea": float(wc.get("elasticity")) * math.pi * float(wc.get("radius")) ** 2, "sag": False}
    if "t_max" not in d:
        unmapped.append("f_max (none given: our default band)")
    if robot.get("description"):
        unmapped.append(f"description: {robot.get('description')}")
    d["source"] = f"WireX {p.name} ({robot.get('name') or p.stem}, {robot.get('author') or 'no author'})"
    if unmapped:
        d["unmapped"] = unmapped
    return d


# --- our TOML -------------------------------------------------------------------------------------
def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):  # an inline table (a cable's pulley)
        return "{" + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(d: dict) -> str:
    """A robot file's table as TOML: its keys, then [winch], [cable], [scenarios.*] and [[cables]]."""
    lines = []
    for k, v in d.items():
        if k not in ("cables", "winch", "cable", "scenarios"):
            lines.append(f"{k} = {_value(v)}")
    if "winch" in d:
        lines += ["", "[winch]"] + [f"{k} = {_value(v)}" for k, v in d["winch"].items()]
    if "cable" in d:
        lines += ["", "[cable]"] + [f"{k} = {_value(v)}" for k, v in d["cable"].items()]
    for name, table in d.get("scenarios", {}).items():
        lines += ["", f"[scenarios.{name}]"] + [f"{k} = {_value(v)}" for k, v in table.items()]
    for c in d.get("cables", []):
        lines += ["", "[[cables]]"] + [f"{k} = {_value(v)}" for k, v in c.items()]
    return "\n".join(lines) + "\n"


def read_foreign(spec: str) -> dict:
    """`caspr:PATH[#SET]` or `wirex:FILE.wcrfx` as a robot file's table."""
    kind, _, rest = spec.partition(":")
    if kind == "caspr":
        return read_caspr(rest)
    if kind == "wirex":
        return read_wirex(rest)
    raise ConfigError(f"--robot {spec}: caspr:PATH or wirex:FILE.wcrfx")


# --- CASPR trajectories --------------------------------------------------------------------------
CASPR_TRAJECTORIES = ("linear_spline_trajectory", "cubic_spline_trajectory", "quintic_spline_trajectory",
                      "cubic_spline_average_velocity_trajectory")


def read_caspr_trajectory(spec: str) -> dict:
    """CASPR's trajectory `FILE.xml#ID` (its joint_trajectories): the kind, the knot times (s,
    absolute), and per knot q and, where the file gives them, q_dot and q_ddot (CASPR's joint
    coordinates: positions, and for a spatial body Euler XYZ angles), plus the file's time_step."""
    path, _, tid = spec.partition("#")
    where = f"--reference-file {spec}"
    if not tid:
        raise ConfigError(f"{where}: name the trajectory, FILE.xml#ID")
    root = _parse(Path(path), "--reference-file")
    el = next((e for e in root.iter() if e.get("id") == tid), None)
    if el is None:
        ids = [e.get("id") for e in root.iter() if e.get("id")]
        raise ConfigError(f"{where}: no trajectory {tid!r}; the file has {', '.join(ids) or 'none'}")
    parent = next((p for p in root.iter() if el in list(p)), None)
    if parent is not None and parent.tag != "joint_trajectories":
        raise ConfigError(f"{where}: {parent.tag} are not read (joint_trajectories are: their q is our pose)")
    if el.tag not in CASPR_TRAJECTORIES:
        raise ConfigError(f"{where}: a {el.tag} is not read (read: {', '.join(CASPR_TRAJECTORIES)})")
    relative = el.get("time_definition", "relative") == "relative"
    times, q, qd, qdd = [], [], [], []
    for i, pt in enumerate(el.iter("point")):
        at = f"{where} point {i + 1}"
        t = float(pt.get("time", "0")) if pt.get("time") is not None else 0.0
        if i == 0 and pt.get("time") not in (None, "0", "0.0"):
            raise ConfigError(f"{at}: the first point is at time 0")
        times.append(t if not relative or i == 0 else times[-1] + t)
        q.append(_floats(pt.findtext("q"), "q", at))
        qd.append(_floats(pt.findtext("q_dot"), "q_dot", at) if pt.find("q_dot") is not None else None)
        qdd.append(_floats(pt.findtext("q_ddot"), "q_ddot", at) if pt.find("q_ddot") is not None else None)
    if len(q) < 2:
        raise ConfigError(f"{where}: a trajectory needs at least two points")
    if len({len(v) for v in q}) != 1:
        raise ConfigError(f"{where}: every point's q must have the same length")
    if any(b < a for a, b in zip(times, times[1:])):
        raise ConfigError(f"{where}: the points' times must not decrease")
    need = {"cubic_spline_trajectory": (qd,), "quintic_spline_trajectory": (qd, qdd)}.get(el.tag, ())
    for arr, what in zip(need, ("q_dot", "q_ddot")):
        if any(v is None for v in arr):
            raise ConfigError(f"{where}: a {el.tag} gives {what} at every point")
    if el.tag == "cubic_spline_average_velocity_trajectory" and (qd[0] is None or qd[-1] is None):
        raise ConfigError(f"{where}: a {el.tag} gives q_dot at its first and last points")
    return {"kind": el.tag, "id": tid, "t": np.array(times), "q": np.array(q, dtype=float),
            "q_dot": qd, "q_ddot": qdd, "time_step": float(el.get("time_step", "0.01"))}
