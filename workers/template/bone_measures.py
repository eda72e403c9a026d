"""Osteometric figures of single tarsal bones, measured on any triangulation of the bone.

Used by :mod:`workers.template.stats` (``template stats``) and the template tests. Every figure is
defined the way it is read on a dry bone or a CT reconstruction, in the foot frame of DESIGN.md
(x heel → toe, y medial, z up):

* talar length: extent of the bone along its long axis (area-weighted principal axis of the
  surface), i.e. posterior process to the front of the head, as the maximum talar length measured
  parallel to the long axis on an osteometric board or a 3D CT model (Martin's M1; Liu et al.
  2020, J Jilin Univ Med Ed 46:102);
* wedge widths: medio-lateral widths of the frontal (y–z) section through the bone's area centre,
  near its plantar and dorsal ends; the cuneiforms are wedges in that section (Sarrafian's Anatomy
  of the Foot and Ankle 3rd ed. 2011, ch. 2);
* cuboid borders: antero-posterior length of the medial and of the lateral border of the cuboid
  (Sarrafian ch. 2: medial ~30 mm, lateral ~20 mm).
"""

from __future__ import annotations

import numpy as np
import trimesh

from workers.template.bone_landmark_rules import principal_axis


def talus_length_mm(talus: trimesh.Trimesh) -> float:
    """Length of the talus along its long axis (posterior process tip to the front of the head)."""
    t = talus.vertices @ principal_axis(talus)
    return float(t.max() - t.min())


def _section_width_at(segments: np.ndarray, z: float) -> float:
    """Medio-lateral extent (y) of the crossings of the section's segments with the line ``z``."""
    a, b = segments[:, 0], segments[:, 1]
    crossing = (a[:, 2] - z) * (b[:, 2] - z) <= 0.0
    a, b = a[crossing], b[crossing]
    dz = b[:, 2] - a[:, 2]
    t = np.where(np.abs(dz) > 1e-12, (z - a[:, 2]) / np.where(np.abs(dz) > 1e-12, dz, 1.0), 0.0)
    y = a[:, 1] + t * (b[:, 1] - a[:, 1])
    return float(np.ptp(y)) if len(y) else 0.0


def frontal_wedge_widths_mm(mesh: trimesh.Trimesh, plantar_fraction: float = 0.2,
                            dorsal_fraction: float = 0.8) -> tuple[float, float]:
    """(plantar width, dorsal width) of the frontal section through the bone's area centre.

    The section is the plane x = const through the area-weighted centre of the surface; the widths
    are its y extents at ``plantar_fraction`` and ``dorsal_fraction`` of its height (away from the
    rounded plantar and dorsal edges, which would make any section narrow there).
    """
    centre = np.average(mesh.triangles_center, axis=0, weights=mesh.area_faces)
    segments = trimesh.intersections.mesh_plane(mesh, [1.0, 0.0, 0.0], centre)
    segments = np.asarray(segments, float).reshape(-1, 2, 3)
    if len(segments) == 0:
        raise ValueError("the frontal plane through the bone's centre does not cut it")
    z0, z1 = segments[..., 2].min(), segments[..., 2].max()
    return (_section_width_at(segments, z0 + plantar_fraction * (z1 - z0)),
            _section_width_at(segments, z0 + dorsal_fraction * (z1 - z0)))


def cuboid_border_lengths_mm(cuboid: trimesh.Trimesh, border_fraction: float = 0.2) -> tuple[float, float]:
    """(medial, lateral) border lengths of the cuboid.

    The bone's long axis is its principal axis projected on the ground (the cuboid points
    antero-laterally, so the foot's x axis would mix length and width); a border is the surface
    within the medial or lateral ``border_fraction`` of the width across that axis, and its length
    is its extent along the axis.
    """
    axis = principal_axis(cuboid) * [1.0, 1.0, 0.0]
    axis /= np.linalg.norm(axis)
    across = np.cross([0.0, 0.0, 1.0], axis)  # horizontal, pointing medially
    v = cuboid.vertices
    s, t = v @ across, v @ axis
    s0, s1 = s.min(), s.max()
    medial = t[s >= s1 - border_fraction * (s1 - s0)]
    lateral = t[s <= s0 + border_fraction * (s1 - s0)]
    return float(np.ptp(medial)), float(np.ptp(lateral))
