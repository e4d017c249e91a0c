"""Inertia of the links rigidly attached beyond a force/torque sensor, from the URDF.

The wrist F/T sensor of a robot measures the wrench its parent link exerts on everything
beyond it (hand, fingers, tool). To recover the contact wrench, the controller subtracts
the gravity and inertial wrench of that payload; its mass, centre of mass and rotational
inertia are read here from the same URDF text both models are built from, by walking the
``fixed`` joints downstream of the sensor link.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = ["Payload", "payload_beyond"]


@dataclass(frozen=True)
class Payload:
    """Rigid payload in the sensor link frame: mass [kg], COM [m], inertia about the COM [kg·m²].

    Args:
        mass: total mass of the payload [kg] (≥ 0).
        com: its centre of mass ``(3,)`` in the sensor link frame [m] (zeros for a massless payload).
        inertia: its rotational inertia ``(3, 3)`` about the COM, sensor link axes [kg·m²].
        links: the links (URDF) or bodies (MJCF) it is made of, the sensor link first.
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    links: tuple[str, ...]


def _origin(el) -> pin.SE3:
    o = el.find("origin")
    xyz = np.zeros(3)
    rpy = np.zeros(3)
    if o is not None:
        if o.get("xyz"):
            xyz = np.array([float(x) for x in o.get("xyz").split()])
        if o.get("rpy"):
            rpy = np.array([float(x) for x in o.get("rpy").split()])
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


def payload_beyond(urdf: str, sensor_link: str) -> Payload:
    """Sum the inertias of ``sensor_link`` and every link attached to it through fixed joints.

    Args:
        urdf: the URDF text (the one both models are built from).
        sensor_link: the link carrying the force/torque sensor; its own inertia is part of the payload.

    Returns:
        The payload, in the frame of ``sensor_link``.

    Raises:
        KeyError: when ``sensor_link`` is not a link of ``urdf``.
        xml.etree.ElementTree.ParseError: when ``urdf`` is not valid XML.
    """
    root = ET.fromstring(urdf)
    links = {l.get("name"): l for l in root.findall("link")}
    if sensor_link not in links:
        raise KeyError(f"link {sensor_link!r} is not in the URDF")
    children: dict[str, list] = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j)
    total = pin.Inertia.Zero()
    names = []
    stack = [(sensor_link, pin.SE3.Identity())]
    while stack:
        name, placement = stack.pop()
        names.append(name)
        inertial = links[name].find("inertial")
        if inertial is not None:
            m = float(inertial.find("mass").get("value"))
            i = inertial.find("inertia")
            I = np.array([[float(i.get("ixx")), float(i.get("ixy")), float(i.get("ixz"))],
                          [float(i.get("ixy")), float(i.get("iyy")), float(i.get("iyz"))],
                          [float(i.get("ixz")), float(i.get("iyz")), float(i.get("izz"))]])
            M_in = _origin(inertial)
            inertia = pin.Inertia(m, M_in.translation, M_in.rotation @ I @ M_in.rotation.T)
            total += placement.act(inertia)
        for j in children.get(name, []):
            if j.get("type") == "fixed":
                stack.append((j.find("child").get("link"), placement * _origin(j)))
    mass = float(total.mass)
    com = np.array(total.lever) if mass > 0 else np.zeros(3)
    return Payload(mass, com, np.array(total.inertia), tuple(names))
