"""Every solid of the Jason rider integrated numerically (quasi-Monte-Carlo: scrambled Sobol
points from a seeded generator) against the corrected mass, mass centre and inertia of
``nohands.yeadon_fixes`` (the ``default`` profile), and against yeadon 2.0.1's own numbers
where those are wrong (docs/profiles.md)."""
from __future__ import annotations

import numpy as np
import pytest

from nohands.yeadon_fixes import piece_properties, solid_properties

SAMPLES_LOG2 = 17  # 131072 scrambled Sobol points per solid (quasi-Monte-Carlo)
SEED = 20261217
# Tolerances, per solid: mass relative; mass centre as a fraction of the solid's height;
# inertia (every element, in yeadon's global frame) as a fraction of its largest moment.
MASS_TOL, COM_TOL, INERTIA_TOL = 0.003, 0.002, 0.004
# Solids whose yeadon numbers are off by more than three tolerances: the moment about the
# long axis of a stadium with a flat part (A: torso, hands, feet) and the mass centre of a
# truncated cone measured from the wrong end (B: neck, head base, upper arms, thighs, calves).
# The others with a flat part (s4, a3, a4, b3, b4) or a cone (a2, b2) are off by less.
DEFECT_A = {"s0", "s1", "s2", "s3", "a5", "a6", "b5", "b6", "j5", "j6", "j7", "j8",
            "k5", "k6", "k7", "k8"}
DEFECT_B = {"s5", "s6", "a0", "a1", "b0", "b1", "j0", "j1", "j2", "j3", "j4",
            "k0", "k1", "k2", "k3", "k4"}


@pytest.fixture(scope="module")
def human(data_path):
    import bicycleparameters as bp

    from nohands.parameters import _quiet

    with _quiet():
        bike = bp.Bicycle("Browser", pathToData=str(data_path))
        bike.add_rider("Jason", reCalc=True)
    return bike.human


def _section_distance(x, y, radius, half_flat):
    """Signed distance-like test of a stadium section: <= 0 inside."""
    outside_flat = np.maximum(np.abs(x) - half_flat, 0.0)
    return np.hypot(outside_flat, y) - radius


def _local_points(solid, rng):
    """Uniform points of the solid in its own frame (stadium 0 at z = 0, stadium 1 at z = h,
    radius and half-flat linear in between, long axis x, or y for an anteroposterior one;
    the semi-ellipsoid on its base at z = 0) and the volume they represent each."""
    from scipy.stats import qmc

    height = solid.height
    unit = qmc.Sobol(3, scramble=True, seed=rng).random_base2(SAMPLES_LOG2).T
    if hasattr(solid, "stads"):
        first, second = solid.stads
        radius = max(first.radius, second.radius)
        reach = radius + max(first.thickness, second.thickness)
        along, across = reach * (2.0 * unit[0] - 1.0), radius * (2.0 * unit[1] - 1.0)
        z = height * unit[2]
        frac = z / height
        r = first.radius + (second.radius - first.radius) * frac
        t = first.thickness + (second.thickness - first.thickness) * frac
        inside = _section_distance(along, across, r, t) <= 0.0
        x, y = (across, along) if solid.alignment == "AP" else (along, across)
        box = 4.0 * reach * radius * height
    else:
        radius = solid.radius
        x, y, z = radius * (2.0 * unit[0] - 1.0), radius * (2.0 * unit[1] - 1.0), height * unit[2]
        inside = (x**2 + y**2) / radius**2 + z**2 / height**2 <= 1.0
        box = 4.0 * radius**2 * height
    points = np.stack([x, y, z])[:, inside]
    return points, box / unit.shape[1]


def _monte_carlo(solid, rot, rng):
    """Mass, mass centre and central inertia in yeadon's global frame, the points placed with
    yeadon's map from the solid's frame: ``pos + R p``."""
    points, volume = _local_points(solid, rng)
    points = np.ravel(solid.pos)[:, None] + rot @ points
    mass = solid.density * volume * points.shape[1]
    com = points.mean(axis=1)
    d = points - com[:, None]
    inertia = mass / points.shape[1] * (np.sum(d * d) * np.eye(3) - d @ d.T)
    return mass, com, inertia


def _solids(human):
    for segment in human.segments:
        for solid in segment.solids:
            yield segment, solid


@pytest.fixture(scope="module")
def integrated(human):
    rng = np.random.default_rng(SEED)
    return {solid.label.split(":")[0]: (segment, solid, _monte_carlo(
        solid, np.asarray(segment.rot_mat), rng)) for segment, solid in _solids(human)}


def _misfit(numeric, mass, com, inertia, height):
    """Each of mass, mass centre, inertia's error in units of its tolerance."""
    m, c, i = numeric
    return (abs(mass / m - 1.0) / MASS_TOL,
            np.max(np.abs(com - c)) / (COM_TOL * height),
            np.max(np.abs(inertia - i)) / (INERTIA_TOL * np.max(np.linalg.eigvalsh(i))))


def _corrected(solid, rot):
    mass, com, local = piece_properties(solid, rot)
    return mass, com, rot @ local @ rot.T


def _yeadon(solid, rot):
    local = np.asarray(solid.rel_inertia)
    return solid.mass, np.ravel(solid.center_of_mass), rot @ local @ rot.T


def test_yeadon_places_stadium_0_at_pos(human):
    """The map the integration uses is yeadon's own: its drawing mesh puts stadium i at height
    i h along the segment's z axis from ``pos``, for the arms and legs (built downward) too,
    on the section boundary used here."""
    for segment, solid in _solids(human):
        if not hasattr(solid, "stads"):
            continue
        rot = np.asarray(segment.rot_mat)
        for i, stadium in enumerate(solid.stads):
            centre = np.ravel(solid.pos) + i * solid.height * rot[:, 2]
            mesh = np.vstack(solid._make_pos(i))  # yeadon's drawing points, global frame
            np.testing.assert_allclose(mesh.mean(axis=1), centre, atol=1e-12)
            local = rot.T @ (mesh - centre[:, None])
            long_axis, short_axis = (local[1], local[0]) if solid.alignment == "AP" else (
                local[0], local[1])
            np.testing.assert_allclose(
                _section_distance(long_axis, short_axis, stadium.radius, stadium.thickness),
                0.0, atol=1e-12)


def test_corrected_solids_match_the_integration(integrated):
    for name, (segment, solid, numeric) in integrated.items():
        corrected = _corrected(solid, np.asarray(segment.rot_mat))
        misfit = _misfit(numeric, *corrected, solid.height)
        assert max(misfit) < 1.0, (name, misfit)


def test_yeadon_solids_differ_where_defective(integrated):
    """yeadon 2.0.1's own numbers are off by more than three tolerances for the defective
    solids (and the integration sees it): the test above is not vacuous. Masses agree."""
    defective = set()
    for name, (segment, solid, numeric) in integrated.items():
        rot = np.asarray(segment.rot_mat)
        gap = _misfit(_corrected(solid, rot), *_yeadon(solid, rot), solid.height)
        seen = _misfit(numeric, *_yeadon(solid, rot), solid.height)
        assert gap[0] < 1e-9, name
        if max(gap) > 3.0:
            defective.add(name)
            quantity = 2 if name in DEFECT_A else 1  # the inertia, or the mass centre
            assert seen[quantity] > 2.0 and gap[3 - quantity] < 1e-6, (name, gap, seen)
    assert defective == DEFECT_A | DEFECT_B
    # yeadon's numbers against ours (s0: about the long axis; j2: mass centre height)
    s0, j2 = integrated["s0"][1], integrated["j2"][1]
    assert s0.rel_inertia[0, 0] == pytest.approx(0.05708, abs=5e-6)
    assert solid_properties(s0)[2][0, 0] == pytest.approx(0.07119, abs=5e-6)
    assert j2.rel_center_of_mass[2, 0] == pytest.approx(0.0843, abs=5e-5)
    assert solid_properties(j2)[1] == pytest.approx(0.1092, abs=5e-5)


def test_segments_combine_their_solids(human, integrated):
    """A segment's corrected numbers are its integrated solids combined."""
    for segment in human.segments:
        parts = [integrated[solid.label.split(":")[0]][2] for solid in segment.solids]
        mass = sum(m for m, _, _ in parts)
        com = sum(m * c for m, c, _ in parts) / mass
        inertia = sum(i + m * ((c - com) @ (c - com) * np.eye(3) - np.outer(c - com, c - com))
                      for m, c, i in parts)
        misfit = _misfit((mass, com, inertia),
                         *_corrected(segment, np.asarray(segment.rot_mat)), segment.length)
        assert max(misfit) < 1.0, (segment.label, misfit)
