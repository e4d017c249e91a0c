"""URDF text utilities shared by every robot builder.

The pinocchio model and the MuJoCo model of a robot are both built from *one* URDF
string produced here, so that they cannot disagree on inertias, joint order or limits.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
from functools import lru_cache

__all__ = [
    "example_robot_data_dir",
    "read_example_robot_urdf",
    "strip_geometry",
    "lock_joints",
    "add_mujoco_compiler_block",
    "add_frame",
    "strip_joint_friction",
]


@lru_cache(maxsize=1)
def example_robot_data_dir() -> str:
    """Directory holding the ``robots/`` tree of the installed example-robot-data.

    example-robot-data ≥ 5 is distributed as a cmeel wheel without a Python module; its
    files live under ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``.

    Returns:
        The absolute path of that folder (looked up once, then cached).

    Raises:
        RuntimeError: when example-robot-data is not installed, or installed without that folder.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - install error
        raise RuntimeError(
            "the package 'example-robot-data' is not installed; "
            "install it with `pip install example-robot-data`"
        ) from exc
    path = str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not os.path.isdir(path):  # pragma: no cover - broken install
        raise RuntimeError(f"example-robot-data is installed but {path!r} does not exist")
    return path


def read_example_robot_urdf(relative_path: str) -> str:
    """Return the text of ``robots/<relative_path>`` from example-robot-data.

    Args:
        relative_path: path below example-robot-data's ``robots/`` folder, e.g.
            ``"panda_description/urdf/panda.urdf"``.

    Returns:
        The file's text.

    Raises:
        FileNotFoundError: when example-robot-data has no such file.
        RuntimeError: when example-robot-data is not installed (:func:`example_robot_data_dir`).
    """
    path = os.path.join(example_robot_data_dir(), relative_path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"example-robot-data has no file {relative_path!r} (looked at {path})")
    with open(path, encoding="utf-8") as f:
        return f.read()


def strip_geometry(urdf: str) -> str:
    """Remove every ``<visual>`` and ``<collision>`` element.

    Dynamics only depend on ``<inertial>``; the collision geometry the simulation needs
    (tool spheres, feet) is added explicitly in MuJoCo so that it matches the contact
    model of the controller.

    Args:
        urdf: the URDF text.

    Returns:
        The text without those elements.
    """
    urdf = re.sub(r"<visual\b.*?</visual>", "", urdf, flags=re.S)
    return re.sub(r"<collision\b.*?</collision>", "", urdf, flags=re.S)


def lock_joints(urdf: str, joint_names: list[str]) -> str:
    """Turn the named joints into ``fixed`` joints (welded at their zero position).

    The child link's inertia stays in the model, rigidly attached to the parent; any
    ``<mimic>`` tag (meaningless on a fixed joint) is removed.

    Args:
        urdf: the URDF text.
        joint_names: the ``prismatic``, ``revolute`` or ``continuous`` joints to weld, each written
            ``<joint name="…" type="…">`` once in ``urdf``.

    Returns:
        The modified text.

    Raises:
        ValueError: when a joint to lock is not found exactly once (absent, already fixed, or written
            with other attributes between ``name`` and ``type``).
    """
    for name in joint_names:
        urdf, count = re.subn(
            r'(<joint\s+name="%s"\s+type=")(?:prismatic|revolute|continuous)(")' % re.escape(name),
            r"\1fixed\2",
            urdf,
        )
        if count != 1:
            raise ValueError(f"joint {name!r} to lock was found {count} times in the URDF (expected once)")
    return re.sub(r"<mimic[^>]*/>", "", urdf)


def add_mujoco_compiler_block(urdf: str) -> str:
    """Append the ``<mujoco><compiler/></mujoco>`` extension MuJoCo's URDF parser reads.

    ``fusestatic="false"`` keeps one MuJoCo body per URDF link (so every frame a task may
    name, e.g. ``panda_hand_tcp``, exists in both models); ``balanceinertia`` stays off so
    the inertias are exactly the URDF's.

    Args:
        urdf: the URDF text; returned unchanged if it already has a ``<mujoco>`` element.

    Returns:
        The text with the block inserted before ``</robot>``.

    Raises:
        ValueError: when ``urdf`` has no closing ``</robot>`` tag.
    """
    block = (
        '<mujoco><compiler fusestatic="false" discardvisual="true" '
        'balanceinertia="false" strippath="false"/></mujoco>'
    )
    if "<mujoco>" in urdf:
        return urdf
    idx = urdf.rfind("</robot>")
    if idx < 0:
        raise ValueError("URDF text has no closing </robot> tag")
    return urdf[:idx] + block + urdf[idx:]


def add_frame(urdf: str, name: str, parent: str, xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    """Add a massless link ``name`` fixed to link ``parent`` at ``xyz`` (parent axes) [m].

    Used for contact frames a description lacks (a sole centre, a hand contact point); both
    pinocchio and MuJoCo (``fusestatic=false``) see it as a frame / body.

    Args:
        urdf: the URDF text.
        name: the new link's name (its fixed joint is ``<name>_joint``).
        parent: the link it is fixed to.
        xyz: its position in the parent link frame [m] (axes aligned with the parent's).

    Returns:
        The text with the link and joint inserted before ``</robot>``.

    Raises:
        ValueError: when ``parent`` is not a link of ``urdf``, ``name`` already is one, or ``urdf`` has
            no closing ``</robot>`` tag.
    """
    if not re.search(r'<link\s+name="%s"' % re.escape(parent), urdf):
        raise ValueError(f"parent link {parent!r} is not in the URDF")
    if re.search(r'<link\s+name="%s"' % re.escape(name), urdf):
        raise ValueError(f"link {name!r} already exists in the URDF")
    x, y, z = (float(c) for c in xyz)
    block = (
        f'<link name="{name}"/>'
        f'<joint name="{name}_joint" type="fixed"><parent link="{parent}"/><child link="{name}"/>'
        f'<origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/></joint>'
    )
    idx = urdf.rfind("</robot>")
    if idx < 0:
        raise ValueError("URDF text has no closing </robot> tag")
    return urdf[:idx] + block + urdf[idx:]


def strip_joint_friction(urdf: str) -> str:
    """Remove the ``friction`` attribute of every ``<dynamics>`` tag (Coulomb joint friction).

    MuJoCo would simulate it as ``frictionloss`` while the controller's model ``h(q, v)`` has
    no dry friction; the viscous ``damping`` is kept (both models have it).

    Args:
        urdf: the URDF text.

    Returns:
        The text without the ``friction`` attributes.
    """
    return re.sub(r'(<dynamics\b[^>]*?)\s+friction="[^"]*"', r"\1", urdf)
