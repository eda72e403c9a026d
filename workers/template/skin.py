"""Skin surface of the reference foot: an implicit soft-tissue envelope around the bones.

The envelope is a smooth union of ellipsoids and round cones (``implicit.py``), each placed from
the key points of :data:`~workers.template.dimensions.REFERENCE` so that the skin follows the
bones: the heel cup about the calcaneal tuberosity, a lateral plantar band and a lifted medial
arch in the midfoot, a forefoot pad under each metatarsal head, five toes from the MTP joints to
``toe_tips`` and the leg up to the transverse cut. It is then

* flattened on the ground plane (smooth intersection with ``z ≥ 0``): the parts reaching below
  the ground form the unloaded footprint (heel, lateral midfoot band, ball, toe pads);
* united with every bone inflated by :data:`MIN_TISSUE_MM` (:data:`MIN_TOE_TISSUE_MM` for the
  phalanges), which guarantees the bones are enclosed by at least that much tissue (the smooth
  minimum never exceeds either argument);
* cut flat at ``dims.cut_height`` (hard intersection, the same plane as the tibia and fibula).

Soft-tissue thicknesses used for the part sizes (normal adults):

* heel pad under the calcaneal tuberosity ``dims.heel_pad_thickness`` (20 mm; Prichasuk 1994;
  seed 004: 22.8 mm), sub-MTH2 pad ``dims.mth2_pad_thickness`` (13 mm; seed 004: 13.2 mm);
* posterior heel ~8 mm behind the tuberosity, skin over the malleoli and the dorsum of the foot
  3–6 mm (Sarrafian's Anatomy of the Foot and Ankle, 3rd ed., ch. 8, topographic anatomy);
* ball width and heel width from ``dims.ball_width`` / ``dims.heel_width`` (Hawes & Sovak 1994).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import trimesh

from workers.errors import MeshError, TemplateError
from workers.template import implicit
from workers.template.dimensions import REFERENCE, FootDimensions

MIN_TISSUE_MM = 2.5
TALAR_HEAD_RADIUS_MM = 9.0  # radius of the talar head's navicular facet (Sarrafian ch. 2)
"""Least soft tissue between a bone and the skin (mm); the tests demand ≥ 1.5 mm after meshing."""
MIN_TOE_TISSUE_MM = 2.0
"""Least tissue around the phalanges, thinner so neighbouring toes stay apart (REFERENCE toe
tips are only 13–15 mm apart; skin + pulp over a distal phalanx is ~2–4 mm, Sarrafian ch. 8)."""

BODY_BLEND_MM = 12.0  # fillet radius joining heel, midfoot, forefoot and leg
TOE_BLEND_MM = 3.0  # small, so the blends between toes do not close the interdigital gaps
GROUND_BLEND_MM = 3.0  # rounds the edge of the footprint
GROUND_SINK_MM = 2.0  # how far the load-bearing parts reach below z = 0 before the ground cut
# The lateral midfoot band sinks deeper so its contact is ~20 mm wide, which gives the arch index
# of a normal foot (0.21–0.26, Cavanagh & Rodgers 1987, J Biomech 20:547).
BAND_SINK_MM = 4.0
DORSAL_TISSUE_MM = 5.0  # skin + extensor tendons over the dorsum (Sarrafian ch. 8)
TOE_TIP_RADII_MM = (11.0, 6.3, 5.9, 5.5, 5.3)  # half-widths of the toe ends, hallux first


def build_skin(
    bones: Mapping[str, trimesh.Trimesh] | None = None,
    dims: FootDimensions = REFERENCE,
    voxel_mm: float = 1.5,
) -> trimesh.Trimesh:
    """Closed, watertight skin surface cut flat at ``dims.cut_height``.

    Parameters
    ----------
    bones : mapping of name to closed mesh, optional
        Bones the skin must enclose by :data:`MIN_TISSUE_MM`. ``None`` builds the template bones
        (``bones.build_bones(dims)``); an empty mapping builds the envelope alone.
    dims : FootDimensions
        Key points the envelope is placed from.
    voxel_mm : float
        Marching-cubes grid spacing (the surface's edge length is about this).

    Returns
    -------
    trimesh.Trimesh
        Outward-oriented genus-0 surface, flat on the ground where the foot touches it
        (z = 0) and flat at the cut (z = ``dims.cut_height``).

    Raises
    ------
    TemplateError
        If the implicit surface cannot be meshed into a closed surface.
    """
    if bones is None:
        from workers.template.bones import build_bones

        bones = build_bones(dims)
    sdf = skin_sdf(bones, dims)
    lower, upper = _sampling_box(dims, bones)
    try:
        mesh = implicit.sdf_to_mesh(sdf, lower, upper, voxel_mm, smooth_iterations=10,
                                    flat_cap_z=dims.cut_height, flat_floor_z=0.0)
    except MeshError as exc:  # the template itself is broken, not the caller's input
        raise TemplateError(f"skin surface could not be built: {exc}") from exc
    return mesh


def skin_sdf(bones: Mapping[str, trimesh.Trimesh], dims: FootDimensions = REFERENCE) -> implicit.SDF:
    """Signed distance (approximate, negative inside) of the skin solid, bones included."""
    envelope = envelope_sdf(dims)
    bone_fields = [
        (implicit.MeshDistanceField(mesh, pitch_mm=0.75, margin_mm=6.0), _tissue_around(name))
        for name, mesh in bones.items()
    ]

    def sdf(points: np.ndarray) -> np.ndarray:
        d = envelope(points)
        for field, tissue in bone_fields:
            near = np.all((points >= field.lower) & (points <= field.upper), axis=1)
            if np.any(near):
                d[near] = implicit.smooth_union(d[near], field(points[near]) - tissue, tissue)
        return np.maximum(d, implicit.sdf_half_space_below(points, dims.cut_height))

    return sdf


def _tissue_around(bone_name: str) -> float:
    return MIN_TOE_TISSUE_MM if "phalanx" in bone_name else MIN_TISSUE_MM


def _sampling_box(dims: FootDimensions, bones: Mapping[str, trimesh.Trimesh]) -> tuple[np.ndarray, np.ndarray]:
    points = np.vstack([np.asarray(dims.toe_tips), np.asarray(dims.metatarsal_head_centers)])
    lower = np.array([-6.0, points[:, 1].min() - 30.0, -2.0])
    upper = np.array([points[:, 0].max() + 6.0, points[:, 1].max() + 30.0, dims.cut_height + 3.0])
    for mesh in bones.values():
        lower = np.minimum(lower, mesh.bounds[0] - MIN_TISSUE_MM - 4.0)
        upper = np.maximum(upper, mesh.bounds[1] + MIN_TISSUE_MM + 4.0)
    lower[2] = -2.0
    upper[2] = dims.cut_height + 3.0
    return lower, upper


# --------------------------------------------------------------------------- the envelope
def envelope_sdf(dims: FootDimensions = REFERENCE) -> implicit.SDF:
    """Soft-tissue envelope without the bone guarantee: body, toes, ground cut (not the top cut)."""

    def sdf(points: np.ndarray) -> np.ndarray:
        body = _union([part(points) for part in _body_parts(dims)], BODY_BLEND_MM)
        toes = np.min([toe(points) for toe in _toe_parts(dims)], axis=0)
        foot = implicit.smooth_union(body, toes, TOE_BLEND_MM)
        above_ground = -np.asarray(points)[:, 2]
        return implicit.smooth_intersect(foot, above_ground, GROUND_BLEND_MM)

    return sdf


def _union(distances: list[np.ndarray], k: float) -> np.ndarray:
    d = distances[0]
    for other in distances[1:]:
        d = implicit.smooth_union(d, other, k)
    return d


def _body_parts(dims: FootDimensions):
    """Heel, midfoot, forefoot pads and leg, each a callable ``points -> distance``.

    Every part is anchored on a key point of ``dims``; the offsets and semi-axes (mm) are
    soft-tissue sizes chosen so the skin meets the published figures checked in
    ``tests/workers/template/test_skin.py`` (heel and ball width, pad thicknesses, arch index).
    """
    a = dims.as_arrays()
    heel_half_width = dims.heel_width / 2.0
    tuberosity = a["calcaneus_tuberosity_plantar"]
    leg_c = a["leg_center_at_cut"]
    leg_rx, leg_ry = dims.leg_semi_axes_at_cut
    ankle = a["ankle_joint_center"]
    # Heel cup: its back at x = 0, widest (heel_width) about 30 mm up, bottom below the ground.
    heel_height = 30.0 + GROUND_SINK_MM
    heel_rx = tuberosity[0] + 16.0
    parts = [
        lambda p: implicit.sdf_ellipsoid(p, (heel_rx, tuberosity[1] - 3.0, heel_height - GROUND_SINK_MM),
                                         (heel_rx, heel_half_width, heel_height)),
    ]
    # Lateral plantar band: heel → 5th metatarsal head, touching the ground all along (the
    # lateral midfoot contact of a normal-arched footprint).
    band_r = 13.0
    mt5 = a["metatarsal_head_centers"][4]
    parts.append(lambda p: implicit.sdf_round_cone(
        p, (tuberosity[0] + 20.0, tuberosity[1] - 12.0, band_r - BAND_SINK_MM),
        (mt5[0] - 10.0, mt5[1] + 4.0, band_r - BAND_SINK_MM), band_r, band_r))
    # Lateral border along the 5th ray, from the 5th metatarsal tuberosity towards the head;
    # centred a third of the way along so it covers the cuboid and the MT5 shaft.
    mt5_base = a["fifth_metatarsal_tuberosity"]
    border = mt5_base + (mt5 - mt5_base) / 3.0
    parts.append(lambda p: implicit.sdf_ellipsoid(
        p, (border[0], border[1] + 6.0, border[2] - 2.0), (45.0, 12.0, 16.0)))
    # Midfoot/dorsum: covers the tarsus from the talar head to the metatarsal bases; its
    # underside rises medially, which makes the medial longitudinal arch.
    navicular = a["navicular_tuberosity"]
    talar_head = a["talar_head_center"]
    mid_top = talar_head[2] + TALAR_HEAD_RADIUS_MM + DORSAL_TISSUE_MM
    # The midfoot spans the navicular tuberosity (medial) to the 5th metatarsal tuberosity (the
    # most lateral bony point of the midfoot), shifted medially so the lateral border stays soft.
    lateral_border_y = a["fifth_metatarsal_tuberosity"][1]
    mid_center = np.array([navicular[0] + 8.0, 0.5 * (navicular[1] + lateral_border_y) + 12.0, 0.5 * (mid_top + 12.0)])
    parts.append(lambda p: implicit.sdf_ellipsoid(
        p, mid_center, (72.0, 0.5 * (navicular[1] - lateral_border_y), 0.5 * (mid_top - 12.0))))
    # Forefoot: one pad per metatarsal head (pad thickness under MTH2 from dims, dorsal cover
    # DORSAL_TISSUE_MM), the MTH1 and MTH5 pads widened to give the ball width, and a transverse
    # roll under all heads so the ball contact is one band.
    parts.extend(_forefoot_parts(dims))
    # Ankle front over the talar neck and head: joins the dorsum to the leg. It ends at the
    # talonavicular joint: reaching 22 mm farther, it left 22 mm of tissue over the navicular and
    # 30 mm over the lateral cuneiform (dorsal cover is ~5–10 mm, Sarrafian ch. 8); now 11 / 20 mm.
    parts.append(lambda p: implicit.sdf_ellipsoid(
        p, (ankle[0] + 14.0, ankle[1] + 2.0, ankle[2] - 8.0), (30.0, 33.0, 30.0)))
    # Leg: an ellipsoid whose equator is the cut section, tapering towards the ankle.
    leg_half_height = leg_c[2] - ankle[2] + 30.0
    parts.append(lambda p: implicit.sdf_ellipsoid(p, leg_c, (leg_rx, leg_ry, leg_half_height)))
    # Achilles tendon: posterior column from the heel up into the leg.
    parts.append(lambda p: implicit.sdf_round_cone(
        p, (heel_rx - 16.0, tuberosity[1] - 2.0, 45.0), (leg_c[0] - leg_rx + 11.0, leg_c[1], leg_c[2]), 16.0, 11.0))
    # Fibular column: the distal third of the fibula is subcutaneous laterally (Sarrafian ch. 8),
    # so the skin follows it from the lateral malleolus to the cut as a smooth ridge.
    lateral_tip = a["lateral_malleolus_tip"]
    fibula_at_cut = (lateral_tip[0] - 2.0, leg_c[1] - 0.8 * leg_ry, leg_c[2])
    parts.append(lambda p: implicit.sdf_round_cone(
        p, lateral_tip + (0.0, 0.0, 10.0), fibula_at_cut, 12.0, 11.0))
    # Malleolar bumps: skin over the malleoli, centred a little above the tips.
    for tip in (a["medial_malleolus_tip"], a["lateral_malleolus_tip"]):
        parts.append(lambda p, t=tip: implicit.sdf_ellipsoid(
            p, (t[0] - 2.0, ankle[1] + 0.85 * (t[1] - ankle[1]), t[2] + 8.0), (13.0, 9.0, 15.0)))
    return parts


def _forefoot_parts(dims: FootDimensions):
    """Pads under the five metatarsal heads and the transverse ball roll below them."""
    heads = np.asarray(dims.metatarsal_head_centers)
    head_radii = np.asarray(dims.metatarsal_head_radii)
    # Ball width is measured between the MTH1 and MTH5 prominences, i.e. along the oblique
    # line of the heads (Hawes & Sovak 1994), so the bone span is taken along that line. The
    # smooth union bulges by up to k / 4 where parts meet; take that off the side tissue.
    ball_line = np.append(heads[0, :2] - heads[4, :2], 0.0)
    bone_span = np.linalg.norm(ball_line) + head_radii[0] + head_radii[4]
    side_tissue = 0.5 * (dims.ball_width - bone_span) - BODY_BLEND_MM / 4.0
    pad_bottom = heads[1, 2] - head_radii[1] - dims.mth2_pad_thickness - GROUND_SINK_MM
    parts = []
    for i, (head, radius) in enumerate(zip(heads, head_radii)):
        top = head[2] + radius + DORSAL_TISSUE_MM
        half_y = radius + (side_tissue if i in (0, 4) else 4.0)
        center = (head[0], head[1], 0.5 * (top + pad_bottom))
        semi = (radius + 9.0, half_y, 0.5 * (top - pad_bottom))
        parts.append(lambda p, c=center, r=semi: implicit.sdf_ellipsoid(p, c, r))
    roll_radius = 11.0
    medial_end = heads[0] + (0.0, head_radii[0] + side_tissue - roll_radius, 0.0)
    lateral_end = heads[4] - (0.0, head_radii[4] + side_tissue - roll_radius, 0.0)
    for end in (medial_end, lateral_end):
        end[2] = roll_radius + pad_bottom
    parts.append(lambda p: implicit.sdf_round_cone(p, medial_end, lateral_end, roll_radius, roll_radius))
    return parts


def _toe_parts(dims: FootDimensions):
    """Each toe: a cone tapering from the MTP joint to mid-toe, a tube to the tip, a pulp pad.

    Toes touch each other at their bases (webbed, as in a real foot) and are separated over
    their distal half: the tube radii :data:`TOE_TIP_RADII_MM` leave at least ~2 mm between
    neighbouring toes whose tips are 13–16 mm apart in ``dims.toe_tips``.
    """
    a = dims.as_arrays()
    heads, head_radii = a["metatarsal_head_centers"], np.asarray(dims.metatarsal_head_radii)
    parts = []
    for head, head_radius, tip, tip_radius in zip(heads, head_radii, a["toe_tips"], TOE_TIP_RADII_MM):
        end = tip - np.array([tip_radius, 0.0, 0.0])
        start = np.array([head[0] + head_radius, head[1], head[2] - 1.0])
        middle = 0.5 * (start + end)
        parts.append(lambda p, s=start, m=middle, rs=head_radius + 2.0, rm=tip_radius:
                     implicit.sdf_round_cone(p, s, m, rs, rm))
        parts.append(lambda p, m=middle, e=end, r=tip_radius: implicit.sdf_round_cone(p, m, e, r, r))
        # Toe pulp: the plantar pad of the distal phalanx, reaching the ground.
        pulp_center = end + np.array([-0.3 * tip_radius, 0.0, 0.0])
        pulp_center[2] = 0.8 * tip_radius - GROUND_SINK_MM
        parts.append(lambda p, c=pulp_center, r=tip_radius: implicit.sdf_ellipsoid(
            p, c, (1.3 * r, 0.85 * r, 0.8 * r)))
    return parts
