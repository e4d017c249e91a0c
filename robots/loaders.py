"""Robots from your own description: :func:`from_urdf` gives the same :class:`~robots.robot.Robot` the
catalogue gives (the catalogue's arms are calls to it).

What a description may hold and what the loader does with it (both the controller's pinocchio model and
MuJoCo's model are built from the one text it returns, so they agree by construction):

* ``revolute`` and ``prismatic`` joints (any axis), ``fixed`` joints; ``continuous`` joints become
  revolute joints with an unbounded angle (MuJoCo's hinge has one angle too; the limits are the
  ``<limit lower upper>`` the description gives, else ±``CONTINUOUS_RANGE`` rad); a free-flyer base with
  ``floating_base=True``.
* refused with a :class:`URDFError` naming the file, the element and the reason: XML that does not parse,
  a root that is not ``<robot>``, ``<mimic>`` joints (unless locked with ``locked_joints``), a link with
  two parent joints (a closed chain), ``planar`` / ``floating`` joints, an actuated joint without a positive
  effort limit.
* Coulomb joint friction (``<dynamics friction>``): the controller's dynamics ``h(q, v)`` has no dry
  friction, so by default it is removed from the description (``joint_friction="remove"``; MuJoCo then
  simulates the robot without it, and the loader says so); ``"keep"`` leaves it to MuJoCo only, so the
  controller's model and the simulated robot differ (the loader says so). Viscous damping and armature
  are in both models.
* Geometry: neither the dynamics nor the contacts use it. The simulation's contacts are the spheres the
  controller's contact model matches (a ``tool_radius`` sphere at the tool frame, four corner spheres per
  sole, a sphere per point foot). The ``<visual>`` meshes are kept for rendering
  (``Simulation(robot, visual=True)``; they do not collide): ``package://PKG/…`` is looked up in
  ``package_dirs``, the URDF file's folder and its parents, and example-robot-data's share folder; a
  relative path is the URDF file's. A mesh MuJoCo cannot decode (``.dae``) is replaced by the link's
  collision mesh when that one can be read, else left out (both said in the notes).

Every such change is listed in ``robot.model_notes`` and printed at load (``verbose``).
"""

from __future__ import annotations

import copy
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .robot import ContactSphere, Foot, Robot

__all__ = ["DescriptionError", "URDFError", "from_urdf", "find_feet", "srdf_pose", "home_configuration",
           "sole_spheres", "standing_configuration", "CONTINUOUS_RANGE"]

#: [rad] the range given to a continuous joint whose description has no limits (never reached in practice)
CONTINUOUS_RANGE = 1e4
SOLE_SPHERE_RADIUS = 0.005  # [m] the four corner spheres of a sole in MuJoCo


class DescriptionError(ValueError):
    """A robot description the loaders cannot turn into a robot (the message names the file, element and
    reason), or whose two models (pinocchio's, MuJoCo's) disagree."""


class URDFError(DescriptionError):
    """A URDF the loader cannot turn into a robot (its message names the file, element and reason)."""


def _read(source: str) -> tuple[str, str]:
    """(text, where): ``source`` is URDF text (starts with ``<``) or a path to a file."""
    if not isinstance(source, (str, os.PathLike)):
        raise TypeError(f"from_urdf source must be a path or URDF text, got {type(source).__name__}")
    source = os.fspath(source)
    if source.lstrip().startswith("<"):
        return source, "<URDF text>"
    if not os.path.isfile(source):
        raise FileNotFoundError(f"no URDF file {source!r}")
    with open(source, encoding="utf-8") as f:
        return f.read(), source


def _parse(text: str, where: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        raise URDFError(f"{where}: not valid XML at line {line}, column {col}: {exc}") from None
    if root.tag != "robot":
        hint = " (an MJCF model? this loader reads URDF)" if root.tag == "mujoco" else ""
        raise URDFError(f"{where}: the root element is <{root.tag}>, expected <robot>{hint}")
    return root


def _check_structure(root: ET.Element, where: str, locked: set[str]) -> None:
    links = {link.get("name") for link in root.findall("link")}
    parents: dict[str, str] = {}
    for j in root.findall("joint"):
        name, kind = j.get("name"), j.get("type")
        if kind in ("planar", "floating"):
            raise URDFError(f"{where}: <joint name={name!r} type={kind!r}>: {kind} joints are not supported "
                            "(a floating base is floating_base=True)")
        if kind not in ("revolute", "continuous", "prismatic", "fixed"):
            raise URDFError(f"{where}: <joint name={name!r}>: unknown joint type {kind!r}")
        if j.find("mimic") is not None and kind != "fixed" and name not in locked:
            raise URDFError(f"{where}: <joint name={name!r}> has a <mimic> tag: mimic joints are not supported "
                            f"(lock it: locked_joints=[{name!r}])")
        child = j.find("child")
        if child is None or child.get("link") not in links:
            raise URDFError(f"{where}: <joint name={name!r}>: its <child link> is missing or not a link")
        c = child.get("link")
        if c in parents:
            raise URDFError(f"{where}: link {c!r} is the child of both {parents[c]!r} and {name!r}: a closed "
                            "kinematic chain, which a tree model cannot hold")
        parents[c] = name


def _prepare(root: ET.Element, where: str, locked: set[str], joint_friction: str, fix_inertias: bool) -> list[str]:
    """Modify the description in place (see the module docstring); the notes of what changed."""
    notes = []
    joints = {j.get("name"): j for j in root.findall("joint")}
    missing = sorted(locked - set(joints))
    if missing:
        raise URDFError(f"{where}: locked_joints names unknown joint(s) {missing}")
    for name in sorted(locked):
        j = joints[name]
        if j.get("type") != "fixed":
            j.set("type", "fixed")
            notes.append(f"joint {name!r} locked at 0 (fixed)")
        for m in j.findall("mimic"):
            j.remove(m)
    placeholders, balanced = [], []
    for link in root.findall("link"):  # inertias a rigid body cannot have
        inertial = link.find("inertial")
        if inertial is None or inertial.find("mass") is None or inertial.find("inertia") is None:
            continue
        m = float(inertial.find("mass").get("value", 0.0))
        i = inertial.find("inertia")
        I = np.array([[float(i.get(a, 0.0)) for a in row] for row in
                      (("ixx", "ixy", "ixz"), ("ixy", "iyy", "iyz"), ("ixz", "iyz", "izz"))])
        ev = np.linalg.eigvalsh(I)
        physical = m >= 0 and ev[0] >= -1e-12 * max(1.0, ev[-1]) and ev[0] + ev[1] >= ev[2] * (1 - 1e-9)
        if physical:
            continue
        if m < 1e-4:  # a placeholder mass on a dummy link: massless instead
            link.remove(inertial)
            placeholders.append(link.get("name"))
        elif fix_inertias and ev[0] >= -1e-9 * max(1.0, ev[-1]):  # the largest moment lowered to A + B
            w, V = np.linalg.eigh(I)
            w = np.maximum(w, 1e-9)
            w[2] = min(w[2], w[0] + w[1])
            J = V @ np.diag(w) @ V.T
            for (a, b), key in zip(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)),
                                   ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")):
                i.set(key, repr(float(J[a, b])))
            balanced.append(link.get("name"))
        else:
            raise URDFError(f"{where}: <link name={link.get('name')!r}>: its inertia is not a rigid body's "
                            f"(principal moments {np.round(ev, 9).tolist()} must be >= 0 and satisfy "
                            "A + B >= C; fix_inertias=True lowers the largest to A + B)")
    if placeholders:
        notes.append(f"link(s) {placeholders}: a placeholder mass (< 0.1 g) with an impossible inertia, made "
                     "massless")
    if balanced:
        notes.append(f"link(s) {balanced}: the largest principal moment of inertia lowered to the sum of the "
                     "other two (the triangle inequality), in both models")
    continuous, friction = [], []
    for name, j in joints.items():
        if j.get("type") == "continuous":
            limit = j.find("limit")
            if limit is None:
                limit = ET.SubElement(j, "limit")
            if limit.get("lower") is None or limit.get("upper") is None:
                limit.set("lower", repr(-CONTINUOUS_RANGE))
                limit.set("upper", repr(CONTINUOUS_RANGE))
            j.set("type", "revolute")
            continuous.append(name)
        dyn = j.find("dynamics")
        if dyn is not None and float(dyn.get("friction", 0.0) or 0.0) != 0.0 and j.get("type") != "fixed":
            friction.append(f"{name} {float(dyn.get('friction')):g}")
            if joint_friction == "remove":
                del dyn.attrib["friction"]
    if continuous:
        notes.append(f"continuous joint(s) {continuous} modelled as revolute joints with one angle, as MuJoCo's "
                     f"hinge (limits: the description's, else ±{CONTINUOUS_RANGE:g} rad)")
    if friction:
        if joint_friction == "remove":
            notes.append("Coulomb joint friction removed from both models (the controller's h(q, v) has none): "
                         + ", ".join(friction) + " [N·m or N]")
        else:
            notes.append("Coulomb joint friction kept in MuJoCo only — the controller's model lacks it and "
                         "tracks with the error it causes: " + ", ".join(friction) + " [N·m or N]")
    for name, j in joints.items():
        if j.get("type") in ("revolute", "prismatic"):
            limit = j.find("limit")
            effort = None if limit is None else limit.get("effort")
            if effort is None or not float(effort) > 0:
                raise URDFError(f"{where}: <joint name={name!r}>: an actuated joint needs <limit effort> > 0 "
                                f"(the motor's torque limit), got {effort!r}")
    return notes


#: mesh files MuJoCo decodes
MUJOCO_MESH_FORMATS = (".stl", ".obj", ".msh")


def _package_dirs(where: str, package_dirs: Sequence[str]) -> list[str]:
    dirs = [os.fspath(d) for d in package_dirs]
    if os.path.isfile(where):
        d = os.path.dirname(os.path.abspath(where))
        while True:
            dirs.append(d)
            parent = os.path.dirname(d)
            if parent == d:
                break
            d = parent
    try:
        from .urdf import example_robot_data_dir

        dirs.append(os.path.dirname(os.path.dirname(example_robot_data_dir())))  # …/share (holds example-robot-data/)
    except RuntimeError:  # pragma: no cover - example-robot-data not installed
        pass
    return dirs


def _resolve_mesh(filename: str, where: str, dirs: Sequence[str]) -> str | None:
    """The absolute path of a URDF mesh ``filename`` (``package://``, ``file://``, relative or absolute), or None."""
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        for d in dirs:
            for candidate in (os.path.join(d, package, rest), os.path.join(d, rest) if os.path.basename(d) == package
                              else None):
                if candidate and os.path.isfile(candidate):
                    return os.path.abspath(candidate)
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    if not os.path.isabs(filename) and os.path.isfile(where):
        filename = os.path.join(os.path.dirname(os.path.abspath(where)), filename)
    return os.path.abspath(filename) if os.path.isfile(filename) else None


def _visual_description(root: ET.Element, where: str, dirs: Sequence[str],
                        collisions: list[dict]) -> tuple[str | None, list[str]]:
    """The description with its ``<visual>`` elements only, every mesh path resolved (see the module), and the
    notes; ``None`` if it has no visual mesh left. ``collisions``: :func:`collision_geometry` (a link's readable
    collision mesh replaces a visual mesh MuJoCo cannot decode)."""
    notes, unresolved, replaced, dropped = [], [], [], []
    readable = {c["link"]: (c["path"], " ".join(repr(x) for x in c["scale"])) for c in collisions
                if c["type"] == "mesh" and c["path"].lower().endswith(MUJOCO_MESH_FORMATS)}
    vis = copy.deepcopy(root)
    kept = 0
    for link in vis.findall("link"):
        collision_mesh = readable.get(link.get("name"))
        for c in link.findall("collision"):
            link.remove(c)
        for v in link.findall("visual"):
            mesh = v.find("geometry/mesh")
            if mesh is None:
                kept += 1
                continue
            path = _resolve_mesh(mesh.get("filename", ""), where, dirs)
            if path is None:
                unresolved.append(mesh.get("filename", ""))
                link.remove(v)
                continue
            if not path.lower().endswith(MUJOCO_MESH_FORMATS):
                if collision_mesh is None:
                    dropped.append(os.path.basename(path))
                    link.remove(v)
                    continue
                replaced.append(os.path.basename(path))
                path, scale = collision_mesh
                mesh.set("scale", scale)
            mesh.set("filename", path)
            kept += 1
    if unresolved:
        notes.append(f"{len(unresolved)} visual mesh(es) not found (looked in {len(dirs)} folders; give "
                     f"package_dirs=): {', '.join(unresolved[:3])}{' …' if len(unresolved) > 3 else ''}")
    if replaced:
        notes.append(f"{len(replaced)} visual mesh(es) MuJoCo cannot decode replaced by the link's collision mesh: "
                     f"{', '.join(replaced[:3])}{' …' if len(replaced) > 3 else ''}")
    if dropped:
        notes.append(f"{len(dropped)} visual mesh(es) MuJoCo cannot decode left out (no readable collision mesh): "
                     f"{', '.join(dropped[:3])}{' …' if len(dropped) > 3 else ''}")
    return (ET.tostring(vis, encoding="unicode") if kept else None), notes


def _xyz(el: ET.Element | None) -> np.ndarray:
    o = None if el is None else el.find("origin")
    return np.array([float(x) for x in o.get("xyz", "0 0 0").split()]) if o is not None else np.zeros(3)


def find_feet(root: ET.Element) -> tuple[list[Foot], list[str]]:
    """The feet a description's collision spheres give, on links whose name says foot, sole or ankle: three or
    more spheres of one radius on one plane of a link are the corners of a sole rectangle (a surface foot: a
    frame ``<link>_sole`` added at its centre on the sole plane, the largest rectangle inside the spheres'
    contact points); one sphere is a point foot (its link's frame, or ``<link>_contact`` added at the sphere's
    centre). Returns the feet and notes; ``root`` gets the added frames.

    Args:
        root: the parsed URDF (``<robot>`` element), modified in place: each foot found gets its frame
            (a massless link on a fixed joint) when the description has none at the contact point.

    Returns:
        The feet (:class:`~robots.robot.Foot`, in the order of the links) and one note per foot.
    """
    feet, notes = [], []
    for link in list(root.findall("link")):
        name = link.get("name", "")
        if not any(k in name.lower() for k in ("foot", "sole", "ankle")):
            continue
        spheres = [(_xyz(c), float(c.find("geometry/sphere").get("radius"))) for c in link.findall("collision")
                   if c.find("geometry/sphere") is not None]
        if len(spheres) >= 3 and len({r for _, r in spheres}) == 1 and np.ptp([p[2] for p, _ in spheres]) < 1e-6:
            P = np.array([p for p, _ in spheres])
            r = spheres[0][1]
            c = np.array([(P[:, 0].max() + P[:, 0].min()) / 2, (P[:, 1].max() + P[:, 1].min()) / 2, P[0, 2] - r])
            half_length = float(np.min(np.abs(P[:, 0] - c[0])))
            half_width = float(np.min(np.abs(P[:, 1] - c[1])))
            frame = f"{name}_sole"
            _add_link(root, frame, name, c)
            feet.append(Foot(frame, "surface", half_length, half_width))
            notes.append(f"foot {frame!r}: a {2 * half_length:.3g} × {2 * half_width:.3g} m sole from {len(P)} "
                         f"collision spheres of {name!r}")
        elif len(spheres) == 1 and "foot" in name.lower():
            p, r = spheres[0]
            frame = name
            if np.linalg.norm(p) > 1e-9:
                frame = f"{name}_contact"
                _add_link(root, frame, name, p)
            feet.append(Foot(frame, "point", radius=r))
            notes.append(f"foot {frame!r}: a point foot, sphere of radius {r:g} m")
    return feet, notes


def _add_link(root: ET.Element, name: str, parent: str, xyz) -> None:
    """A massless link fixed to ``parent`` at ``xyz`` (a contact frame both models see)."""
    ET.SubElement(root, "link", name=name)
    j = ET.SubElement(root, "joint", name=f"{name}_joint", type="fixed")
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=name)
    ET.SubElement(j, "origin", xyz=" ".join(repr(float(x)) for x in xyz), rpy="0 0 0")


def collision_geometry(root: ET.Element, where: str, dirs: Sequence[str]) -> list[dict]:
    """The description's ``<collision>`` elements: ``{"link", "type" (sphere, box, cylinder, mesh), "size" (radius;
    full sides; radius and length), "origin" (xyz, rpy in the link frame), "path", "scale"}`` (mesh paths
    resolved; a mesh not found is left out).

    Args:
        root: the parsed URDF (``<robot>`` element); not modified.
        where: the URDF file's path (relative mesh paths are its folder's), or ``"<URDF text>"``.
        dirs: the folders where ``package://PKG/…`` mesh paths are looked up (``PKG`` in them).

    Returns:
        One dict per ``<collision>`` element of a supported shape, in the description's order; sizes [m],
        ``"origin"`` a ``pinocchio.SE3``, ``"path"`` and ``"scale"`` (per axis [-]) for meshes only.
    """
    from .payload import _origin

    out = []
    for link in root.findall("link"):
        for c in link.findall("collision"):
            g = c.find("geometry")
            if g is None or not len(g):
                continue
            el = g[0]
            item = {"link": link.get("name"), "type": el.tag, "origin": _origin(c)}
            if el.tag == "sphere":
                item["size"] = (float(el.get("radius")),)
            elif el.tag == "box":
                item["size"] = tuple(float(x) for x in el.get("size").split())
            elif el.tag == "cylinder":
                item["size"] = (float(el.get("radius")), float(el.get("length")))
            elif el.tag == "mesh":
                path = _resolve_mesh(el.get("filename", ""), where, dirs)
                if path is None:
                    continue
                item["path"] = path
                item["scale"] = tuple(float(x) for x in el.get("scale", "1 1 1").split())
            else:
                continue
            out.append(item)
    return out


def _deepest_link(model: pin.Model) -> str | None:
    """The body frame with the most joints above it (the end of the longest chain), last on ties."""
    best, depth = None, -1
    for f in model.frames:
        if f.type != pin.FrameType.BODY:
            continue
        d = len(model.supports[f.parentJoint])
        if d >= depth:
            best, depth = f.name, d
    return best


def sole_spheres(feet: Sequence[Foot]) -> list[ContactSphere]:
    """MuJoCo contact geometry matching the controller's contact model: four spheres at the corners of each
    sole rectangle, their lowest points on the sole plane (sole frame z = 0); one sphere centred on each
    point foot's frame.

    Args:
        feet: the robot's feet; a surface foot's spheres have radius ``SOLE_SPHERE_RADIUS`` (5 mm), a point
            foot's its ``radius``; each sphere is on the foot's ``body`` (default its ``frame``).

    Returns:
        The spheres, foot by foot.
    """
    out = []
    for f in feet:
        if f.kind == "surface":
            r = SOLE_SPHERE_RADIUS
            for sx in (1.0, -1.0):
                for sy in (1.0, -1.0):
                    out.append(ContactSphere(f.body or f.frame, r, (sx * f.half_length, sy * f.half_width, r)))
        else:
            out.append(ContactSphere(f.body or f.frame, f.radius))
    return out


def contact_geometry(tool_frame: str | None, tool_radius: float, feet: Sequence[Foot],
                     extra: Sequence[ContactSphere] = ()) -> list[ContactSphere]:
    """The simulation's contact spheres: the tool's (``tool_radius`` > 0), the feet's (:func:`sole_spheres`), then
    ``extra``.

    Args:
        tool_frame: the tool frame, centre of the tool's sphere; ``None``: no tool sphere.
        tool_radius: radius of the tool's sphere [m]; ≤ 0: no tool sphere.
        feet: the robot's feet.
        extra: more spheres (hands, knees), appended as they are.

    Returns:
        The spheres, in that order.
    """
    tool = [ContactSphere(tool_frame, float(tool_radius))] if tool_frame is not None and tool_radius > 0 else []
    return tool + sole_spheres(feet) + list(extra)


def standing_configuration(model: pin.Model, q: np.ndarray, feet: Sequence[Foot]) -> np.ndarray:
    """``q`` with the base raised or lowered so that the lowest foot touches the ground z = 0 (a sole frame on
    it, a point foot's sphere touching it); x, y and orientation kept.

    Args:
        model: the pinocchio model of a floating-base robot.
        q: a configuration ``(nq,)`` (pinocchio order: the base first, ``q[2]`` its height [m]); not modified.
        feet: the feet whose lowest one is put on the ground (at least one).

    Returns:
        A copy of ``q`` with ``q[2]`` shifted.

    Raises:
        ValueError: when ``feet`` is empty.
    """
    q = np.array(q, dtype=float)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    clearance = [data.oMf[model.getFrameId(f.frame)].translation[2] - f.radius for f in feet]
    q[2] -= min(clearance)
    return q


def home_configuration(model: pin.Model, q_home: Sequence[float] | dict[str, float] | None, floating_base: bool,
                       feet: Sequence[Foot]) -> np.ndarray:
    """``q_home`` as a full configuration: given whole, it is used as it is; ``None`` or a mapping
    ``{joint: value}`` gives those joint values and zeros (clipped into the limits) for the others, and with a
    floating base the base upright at x = y = 0, lowered so that its lowest foot touches the ground z = 0.

    Args:
        model: the robot's pinocchio model.
        q_home: a whole configuration ``(nq,)`` (pinocchio order; a floating base first, quaternion
            ``(x, y, z, w)``), a mapping ``{joint name: value}`` [rad or m] for some 1-DoF joints, or ``None``.
        floating_base: whether the model's first joint is a free flyer (``q[:7]``).
        feet: the feet that stand on the ground (none: the base stays at z = 0).

    Returns:
        The configuration ``(nq,)``. A whole ``q_home`` is returned without a size check (:class:`Robot` makes it).

    Raises:
        KeyError: when the mapping names a joint that is not a 1-DoF joint of the model (closest names listed).
    """
    if q_home is not None and not isinstance(q_home, dict):
        return np.asarray(q_home, dtype=float)
    q0 = pin.neutral(model)
    first = 7 if floating_base else 0
    q0[first:] = np.clip(0.0, model.lowerPositionLimit[first:], model.upperPositionLimit[first:])
    for joint, value in (q_home or {}).items():
        if not model.existJointName(joint) or model.joints[model.getJointId(joint)].nq != 1:
            from .robot import close_matches_message

            raise KeyError(close_matches_message("joint", joint, list(model.names)[1 + floating_base:]))
        q0[model.idx_qs[model.getJointId(joint)]] = float(value)
    if floating_base:
        q0[:7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
        if feet:
            q0 = standing_configuration(model, q0, feet)
    return q0


def srdf_pose(urdf: str, srdf: str, name: str) -> dict[str, float]:
    """The joint values of the SRDF ``<group_state name=…>`` (``urdf``: a path or text; ``srdf``: a path), as the
    ``q_home`` mapping of :func:`from_urdf`.

    Args:
        urdf: the robot's URDF: a path (``str`` or ``os.PathLike``) or the URDF text.
        srdf: the path of the SRDF file.
        name: the ``<group_state name>`` to read, e.g. ``"half_sitting"``, ``"standing"``.

    Returns:
        ``{joint name: value}`` [rad or m] of every 1-DoF joint of the model.

    Raises:
        KeyError: when the SRDF has no group state ``name`` (those it has are listed).
        FileNotFoundError: when ``urdf`` is a path to no file.
        ValueError: when ``srdf`` is not a readable file (pinocchio's error).
        TypeError: when ``urdf`` is neither a path nor text.
    """
    text, _ = _read(urdf)
    model = pin.buildModelFromXML(text)
    pin.loadReferenceConfigurations(model, os.fspath(srdf), False)
    if name not in model.referenceConfigurations:
        states = sorted(e.key() for e in model.referenceConfigurations)
        raise KeyError(f"{srdf}: no group_state {name!r} (has {states})")
    q = model.referenceConfigurations[name]
    return {model.names[j]: float(q[model.idx_qs[j]]) for j in range(1, model.njoints) if model.joints[j].nq == 1}


def _check_with_mujoco(robot: Robot, where: str) -> None:
    try:
        import mujoco  # noqa: F401  (the controller side runs without it)
    except ImportError:  # pragma: no cover
        return
    from .mjcf import check_against_mujoco

    try:
        check_against_mujoco(robot)
    except DescriptionError:
        raise
    except ValueError as exc:  # MuJoCo's compiler: "Error: … Element name 'x', id n"
        raise URDFError(f"{where}: MuJoCo cannot build it: {' '.join(str(exc).split())}") from None


def from_urdf(
    source: str | os.PathLike,
    *,
    tool_frame: str | None = None,
    ft_frame: str | None = None,
    q_home: Sequence[float] | dict | None = None,
    floating_base: bool = False,
    feet: Sequence[Foot] | str = (),
    name: str | None = None,
    locked_joints: Sequence[str] = (),
    joint_friction: str = "remove",
    tool_radius: float = 0.01,
    contact_spheres: Sequence[ContactSphere] = (),
    torque_rate_limit: float | Sequence[float] | None = None,
    torque_rate_period: float | None = None,
    package_dirs: Sequence[str] = (),
    fix_inertias: bool = False,
    check: bool = True,
    description: str | None = None,
    verbose: bool = True,
) -> Robot:
    """A :class:`~robots.robot.Robot` from a URDF file (or its text), for the controller and for MuJoCo.

    Args:
        source: path of a ``.urdf`` file, or URDF text.
        tool_frame: the end-effector frame (default for a fixed base: the end of the longest chain; for a
            floating base none). The simulation puts a ``tool_radius`` contact sphere centred on it.
        ft_frame: link carrying a wrist force/torque sensor (MuJoCo simulates it; everything beyond it is
            the payload the controller compensates), or ``None``.
        q_home: the default configuration (``nq`` values, pinocchio order; a floating base first, quaternion
            ``(x, y, z, w)``), or a mapping ``{joint: value}`` [rad or m] (e.g. :func:`srdf_pose`) for some
            joints; default: zeros clipped into the joint limits. Unless given whole, a floating base stands
            upright with its lowest foot on the ground z = 0.
        floating_base: give the root link a free-flyer joint (legged robots, humanoids); default ``False``.
        feet: the feet of a floating-base robot (:class:`~robots.robot.Foot`: sole rectangles or point
            feet), or ``"auto"``: found from the collision spheres (:func:`find_feet`); each gets its MuJoCo
            contact spheres.
        name: the robot's name (default: the ``<robot name>``, else ``"robot"``).
        locked_joints: joints welded at 0 (grippers, mimic fingers).
        joint_friction: ``"remove"`` (default) or ``"keep"`` the Coulomb joint friction (see the module).
        tool_radius: radius of the tool's contact sphere [m], default 0.01 (0: none).
        contact_spheres: more MuJoCo contact spheres (hands, knees).
        torque_rate_limit: the robot interface's torque-rate limit [N·m/s or N/s], one value for every
            actuated joint or one per joint, finite and > 0; ``None`` (default): not known (see
            :class:`~robots.robot.Robot`).
        torque_rate_period: the period at which the interface checks that rate [s], finite and > 0;
            ``None`` (default): the controller's period.
        package_dirs: folders where ``package://PKG/…`` mesh paths are looked up first (``PKG`` in them).
        fix_inertias: a link inertia that violates the triangle inequality ``A + B ≥ C`` gets its largest
            principal moment lowered to ``A + B`` (in both models, noted) instead of being refused. A
            placeholder mass below 0.1 g with an impossible inertia is always made massless (noted).
        check: when MuJoCo is installed, build the simulated robot once and compare it with the controller's
            model (:func:`robots.check_against_mujoco`: mass matrix, free accelerations, body placements);
            default ``True``.
        description: one line about the robot (default: the source).
        verbose: print the model notes (``robot.model_notes``) at load (to stderr); default ``True``.

    Returns:
        The robot; ``robot.model_notes`` lists what the loader changed in the description.

    Raises:
        FileNotFoundError: when ``source`` is a path to no file.
        URDFError: when the description is one the loader refuses (see the module), ``feet="auto"`` finds
            no foot, or pinocchio or MuJoCo cannot build it (its message, which names the element).
        DescriptionError: when the two models disagree (with ``check``).
        KeyError: when a frame or link name (``tool_frame``, ``ft_frame``, a foot's frame, a joint of a
            ``q_home`` mapping) is not in the model (closest names listed).
        ValueError: when ``joint_friction`` is neither ``"remove"`` nor ``"keep"``, ``tool_radius`` is
            negative or not finite, ``feet`` is a string other than ``"auto"``, a whole ``q_home`` has not
            ``nq`` values, or ``torque_rate_limit`` / ``torque_rate_period`` is not finite and > 0.
        TypeError: when ``source`` is neither a path nor text, or an entry of ``feet`` is not a
            :class:`~robots.robot.Foot`.
    """
    if joint_friction not in ("remove", "keep"):
        raise ValueError(f"joint_friction must be 'remove' or 'keep', got {joint_friction!r}")
    if not (np.isfinite(tool_radius) and tool_radius >= 0):
        raise ValueError(f"tool_radius must be finite and >= 0 [m], got {tool_radius!r}")
    text, where = _read(source)
    root = _parse(text, where)
    locked = set(locked_joints)
    _check_structure(root, where, locked)
    notes = _prepare(root, where, locked, joint_friction, fix_inertias)
    if isinstance(feet, str):
        if feet != "auto":
            raise ValueError(f"feet must be a sequence of robots.Foot or 'auto', got {feet!r}")
        feet, foot_notes = find_feet(root)
        if not feet:
            raise URDFError(f"{where}: feet='auto' found no foot: no link named foot / sole / ankle has one "
                            "collision sphere or a rectangle of them; give feet=[robots.Foot(...)]")
        notes += foot_notes
    dirs = _package_dirs(where, package_dirs)
    collisions = collision_geometry(root, where, dirs)
    visual_urdf, visual_notes = _visual_description(root, where, dirs, collisions)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    urdf = ET.tostring(root, encoding="unicode")
    try:
        model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer()) if floating_base else pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as exc:
        raise URDFError(f"{where}: pinocchio cannot build a model: {exc}") from None
    if tool_frame is None and not floating_base:
        tool_frame = _deepest_link(model)
    feet = tuple(feet)
    for foot in feet:
        if not isinstance(foot, Foot):
            raise TypeError(f"feet must be robots.Foot objects, got {type(foot).__name__}")
        if not model.existFrame(foot.frame):
            from .robot import close_matches_message

            raise KeyError(close_matches_message("frame", foot.frame, [f.name for f in model.frames]))
    q_home = home_configuration(model, q_home, floating_base, feet)
    spheres = contact_geometry(tool_frame, tool_radius, feet, contact_spheres)
    robot = Robot(name or root.get("name") or "robot", urdf, tool_frame=tool_frame, q_home=q_home,
                  contact_spheres=spheres, ft_sensor_link=ft_frame, floating_base=floating_base, feet=feet,
                  model=model, torque_rate_limit=torque_rate_limit, torque_rate_period=torque_rate_period,
                  description=description or f"from {where}")
    robot.visual_urdf = visual_urdf
    robot.collision_geometry = collisions
    robot.model_notes = notes + visual_notes
    robot.simulation_differences = [n for n in notes if "MuJoCo only" in n]
    if check:
        _check_with_mujoco(robot, where)
    if verbose:
        for note in robot.model_notes:
            print(f"robots.from_urdf({os.path.basename(where)}): {note}", file=sys.stderr)
    return robot
