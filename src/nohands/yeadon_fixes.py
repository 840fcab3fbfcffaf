"""Mass, mass centre and inertia of yeadon's solids, integrated afresh (``default`` profile).

yeadon 2.0.1 (Yeadon 1990's stadium solids) gets two things wrong, found by integrating every
solid of the Jason rider numerically (``tests/test_yeadon_solids.py``):

* the moment of a stadium solid about the long (mediolateral) axis of its cross-section
  takes the flat part's second moment about the *short* axis, ``4 r t^3 / 3``, where the
  long axis needs ``4 r^3 t / 3`` (Jason's pelvis solid s0: 0.05708 against 0.07119 kg m^2);
* a truncated cone (both stadia circles) has its mass centre measured from the wrong end:
  yeadon swaps the two stadia when the first is a circle and measures back from the far end
  only when the swapped-in one has a thickness (Jason's mid-thigh solid j2: 0.0843 m above
  its first stadium against 0.1092 m, of a height of 0.1935 m).

Here a stadium solid is integrated exactly in its height (Gauss-Legendre; the integrands are
polynomials of degree <= 4) with the cross-section's area and second moments in closed form,
so a circle, a cone or a swapped pair needs no special case. The semi-ellipsoid (the top of
the head, s7) is yeadon's formula, restated. Positions and orientations stay yeadon's: a
solid's stadium 0 is at its ``pos`` and stadium 1 a height ``h`` along the segment's z axis
(also for the arms and legs, which yeadon builds downward).

yeadon also scales a human to its measured mass by scaling the ``Human`` class' densities in
place, so every later human of a process starts from the earlier one's densities and its
numbers differ in the last bit from the same human built first; ``own_densities`` gives the
class yeadon's own densities back before a human is built, so every load is a process' first.
"""
from __future__ import annotations

import copy
import importlib.util
from functools import lru_cache

import numpy as np

__all__ = ["own_densities", "piece_properties", "solid_properties", "stadium_section"]

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(4)  # exact up to degree 7
_ZETA = 0.5 * (_NODES + 1.0)  # fraction of the height, on [0, 1]
_WEIGHT = 0.5 * _WEIGHTS


def own_densities() -> None:
    """Reset ``yeadon.Human``'s segmental densities to yeadon's own (call before building a
    human; module docstring)."""
    from yeadon.human import Human

    Human.segmental_densities = copy.deepcopy(_yeadon_densities())


@lru_cache(maxsize=1)
def _yeadon_densities() -> dict:
    """The densities as yeadon's source defines them: those of a fresh copy of
    ``yeadon.human`` (the loaded class' may be scaled by any earlier human of the process)."""
    from yeadon import human

    spec = importlib.util.spec_from_file_location(human.__name__, human.__file__)
    fresh = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fresh)
    return fresh.Human.segmental_densities


def stadium_section(radius, half_flat):
    """Area, ``int y^2 dA`` and ``int x^2 dA`` of a stadium cross-section.

    The section is a rectangle ``2 t`` (along x, the long axis) by ``2 r`` closed by two half
    discs of radius ``r`` centred at ``x = +-t``. ``int y^2 dA`` gives the moment about the
    long axis: the rectangle contributes ``2 t (2 r)^3 / 12 = 4 r^3 t / 3`` (defect A).
    """
    r, t = np.asarray(radius, dtype=float), np.asarray(half_flat, dtype=float)
    area = 4.0 * r * t + np.pi * r**2
    about_long = 4.0 * t * r**3 / 3.0 + np.pi * r**4 / 4.0
    # half discs: int (t + u)^2 = A t^2 + 2 t int u + int u^2, int u = 2 r^3 / 3 per half disc
    about_short = (4.0 * r * t**3 / 3.0 + np.pi * r**2 * t**2 + 8.0 * r**3 * t / 3.0
                   + np.pi * r**4 / 4.0)
    return area, about_long, about_short


def _stadium_solid(solid) -> tuple[float, float, np.ndarray]:
    first, second = solid.stads
    height, density = float(solid.height), float(solid.density)
    radius = first.radius + (second.radius - first.radius) * _ZETA
    half_flat = first.thickness + (second.thickness - first.thickness) * _ZETA
    area, about_long, about_short = stadium_section(radius, half_flat)
    z = height * _ZETA
    scale = density * height
    mass = scale * (_WEIGHT @ area)
    z_com = scale * (_WEIGHT @ (z * area)) / mass  # from stadium 0, always (defect B)
    axial = scale * (_WEIGHT @ (z**2 * area)) - mass * z_com**2
    moments = [scale * (_WEIGHT @ about_long) + axial, scale * (_WEIGHT @ about_short) + axial,
               scale * (_WEIGHT @ (about_long + about_short))]
    if solid.alignment == "AP":  # long axis anteroposterior: local y
        moments[0], moments[1] = moments[1], moments[0]
    return float(mass), float(z_com), np.diag(moments)


def _semiellipsoid(solid) -> tuple[float, float, np.ndarray]:
    r, height, density = float(solid.radius), float(solid.height), float(solid.density)
    mass = density * 2.0 * np.pi * r**2 * height / 3.0
    z_com = 3.0 * height / 8.0
    lateral = 2.0 * np.pi * density * r**4 * height / 15.0  # int x^2 dm
    axial = 2.0 * np.pi * density * r**2 * height**3 / 15.0 - mass * z_com**2  # about the com
    return mass, z_com, np.diag([lateral + axial, lateral + axial, 2.0 * lateral])


def solid_properties(solid) -> tuple[float, float, np.ndarray]:
    """(mass [kg], mass centre's height above the solid's ``pos`` along its z axis [m],
    central inertia in the solid's own axes [kg m^2]) of a yeadon solid."""
    if hasattr(solid, "stads"):
        return _stadium_solid(solid)
    return _semiellipsoid(solid)


def piece_properties(piece, rot_mat) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, mass centre (yeadon's global frame) and central inertia in the axes of the owning
    segment (``rot_mat``: segment axes to global) of a yeadon segment or solid."""
    rot = np.asarray(rot_mat, dtype=float)
    solids = getattr(piece, "solids", None) or [piece]
    masses, centres, inertias = [], [], []
    for solid in solids:
        mass, z_com, inertia = solid_properties(solid)
        masses.append(mass)
        centres.append(np.ravel(solid.pos) + z_com * rot[:, 2])
        inertias.append(inertia)
    total = sum(masses)
    com = sum(m * c for m, c in zip(masses, centres, strict=True)) / total
    inertia = np.zeros((3, 3))
    for mass, centre, own in zip(masses, centres, inertias, strict=True):
        offset = rot.T @ (centre - com)
        inertia += own + mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    return float(total), com, inertia
