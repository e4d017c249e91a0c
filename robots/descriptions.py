"""The project's own small robot descriptions (URDF text): the 1-DOF and 2-DOF robots of the textbook
force-control examples.

- ``slider1d``: a point mass ``m`` on a prismatic joint ``x`` along the world x axis
  (gravity is orthogonal to the joint and plays no role).
- ``cartesian2d``: the 2-DOF Cartesian robot of the slanted-surface exercise. The vertical joint ``q2``
  (world z, against gravity) carries the carriage of mass ``m2`` and the horizontal stage;
  the horizontal joint ``q1`` (world x) carries the effector of mass ``m1``. Hence
  ``M = diag(m1 + m2, m1)`` in pinocchio's joint order ``[q2, q1]`` and the gravity load
  is ``(m1 + m2) g`` on ``q2``, exactly the exercise's ``diag(m1, m1 + m2)`` written in the
  order ``[q1, q2]``.

Both end in a massless ``tool`` frame at the centre of the contact sphere that MuJoCo
gets (see :mod:`robots.catalog`).
"""

from __future__ import annotations

__all__ = ["slider1d_urdf", "cartesian2d_urdf"]


def _point_mass_inertial(mass: float, radius: float = 0.02) -> str:
    # A solid sphere: the rotational inertia is irrelevant for prismatic joints but must
    # be positive for MuJoCo to accept a moving body.
    i = 0.4 * mass * radius**2
    return (
        f'<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass!r}"/>'
        f'<inertia ixx="{i!r}" ixy="0" ixz="0" iyy="{i!r}" iyz="0" izz="{i!r}"/></inertial>'
    )


def _check_mass(name: str, value: float) -> float:
    value = float(value)
    if not value > 0.0 or value != value or value == float("inf"):
        raise ValueError(f"{name} must be a finite positive mass in kg, got {value!r}")
    return value


def slider1d_urdf(mass: float = 1.0, effort: float = 1000.0, travel: float = 2.0) -> str:
    """URDF of a mass ``mass`` [kg] on a prismatic joint ``x`` (range ±``travel`` m).

    The joint moves the link ``slider`` along the world x axis from the fixed ``base``; the massless
    ``tool`` frame sits at the mass's centre.

    Args:
        mass: the moving point mass ``m`` [kg], finite and > 0 (a small solid sphere, so that MuJoCo
            accepts the body; its rotational inertia plays no role for a prismatic joint).
        effort: the joint's force limit ``<limit effort>`` [N] (the motor's range in MuJoCo).
        travel: the joint's range ``[−travel, travel]`` [m].

    Returns:
        The URDF text (geometry-free: neither model needs a shape).

    Raises:
        ValueError: when ``mass`` is not a finite positive number.
    """
    mass = _check_mass("mass", mass)
    return f"""<?xml version="1.0"?>
<robot name="slider1d">
  <link name="base"/>
  <link name="slider">{_point_mass_inertial(mass)}</link>
  <link name="tool"/>
  <joint name="x" type="prismatic">
    <parent link="base"/><child link="slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit effort="{effort!r}" lower="{-travel!r}" upper="{travel!r}" velocity="10.0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="slider"/><child link="tool"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""


def cartesian2d_urdf(m1: float = 1.0, m2: float = 1.0, effort: float = 1000.0, travel: float = 10.0) -> str:
    """URDF of the exercise's Cartesian robot: ``q2`` vertical carries ``m2``, ``q1`` horizontal carries ``m1``.

    Joint order (pinocchio's, hence ``q``, ``v`` and ``τ``): ``[q2 (world z), q1 (world x)]``; the mass
    matrix is ``diag(m1 + m2, m1)`` in that order (see the module).

    Args:
        m1: mass of the effector on the horizontal joint ``q1`` [kg], finite and > 0.
        m2: mass of the carriage on the vertical joint ``q2`` [kg], finite and > 0 (it also carries ``m1``).
        effort: both joints' force limit ``<limit effort>`` [N].
        travel: both joints' range ``[−travel, travel]`` [m].

    Returns:
        The URDF text (geometry-free).

    Raises:
        ValueError: when ``m1`` or ``m2`` is not a finite positive number.
    """
    m1 = _check_mass("m1", m1)
    m2 = _check_mass("m2", m2)
    return f"""<?xml version="1.0"?>
<robot name="cartesian2d">
  <link name="base"/>
  <link name="carriage">{_point_mass_inertial(m2)}</link>
  <link name="effector">{_point_mass_inertial(m1)}</link>
  <link name="tool"/>
  <joint name="q2" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="{effort!r}" lower="{-travel!r}" upper="{travel!r}" velocity="20.0"/>
  </joint>
  <joint name="q1" type="prismatic">
    <parent link="carriage"/><child link="effector"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit effort="{effort!r}" lower="{-travel!r}" upper="{travel!r}" velocity="20.0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="effector"/><child link="tool"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""
