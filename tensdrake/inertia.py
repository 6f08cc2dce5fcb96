"""Mass and rotational inertia of struts (solid cylinders) and platforms (prismatic plates).

Inertias are about the body frame at the centre of mass: a strut's z axis along its length, a
platform's z axis normal to the plate. Checked against the reference file's Simscape values.
"""

from __future__ import annotations

import math

import numpy as np

from .model import Platform


def cylinder_inertia(mass: float, diameter: float, length: float) -> np.ndarray:
    """Principal moments (Ixx, Iyy, Izz) of a solid cylinder along z.

    Args:
        mass: kg.
        diameter: m.
        length: m.

    Returns:
        The moments, kg m^2.
    """
    r2 = (diameter / 2.0) ** 2
    ixx = mass * (3.0 * r2 + length ** 2) / 12.0
    return np.array([ixx, ixx, mass * r2 / 2.0])


def platform_area(p: Platform) -> float:
    """The plate's face area (hexagon: ``width`` across flats; triangle, disk: ``width`` twice the
    circumradius).

    Args:
        p: the platform.

    Returns:
        The area, m^2.
    """
    if p.shape == "hexagon":      # width across flats
        return math.sqrt(3.0) / 2.0 * p.width ** 2
    if p.shape == "triangle":     # width = 2 x circumradius
        side = p.width / 2.0 * math.sqrt(3.0)
        return math.sqrt(3.0) / 4.0 * side ** 2
    return math.pi * (p.width / 2.0) ** 2  # disk


def platform_mass(p: Platform) -> float:
    """The plate's mass: density x area x thickness.

    Args:
        p: the platform.

    Returns:
        The mass, kg.
    """
    return p.density * platform_area(p) * p.thickness


def platform_inertia(p: Platform) -> np.ndarray:
    """Principal moments (Ixx, Iyy, Izz) of the plate about its centroid.

    Args:
        p: the platform.

    Returns:
        The moments, kg m^2 (z normal to the plate).
    """
    m = platform_mass(p)
    if p.shape == "hexagon":
        side = p.width / math.sqrt(3.0)
        izz = m * 5.0 / 12.0 * side ** 2
    elif p.shape == "triangle":
        side = p.width / 2.0 * math.sqrt(3.0)
        izz = m * side ** 2 / 12.0
    else:
        izz = m * (p.width / 2.0) ** 2 / 2.0
    ixx = izz / 2.0 + m * p.thickness ** 2 / 12.0
    return np.array([ixx, ixx, izz])
