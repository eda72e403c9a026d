"""Skeleton layout: the joint positions the bone shapes are built around.

The key points of :class:`~workers.template.dimensions.FootDimensions` fix the metatarsal heads,
the calcaneus, the malleoli, the talar dome and the toe tips. The tarsometatarsal (Lisfranc) line
and the talar head are *derived* here from anatomical bone lengths, so that the medial and
lateral columns close without bones overlapping:

* each metatarsal keeps the direction ``head centre − base centre`` of the dimensions (hence the
  first metatarsal declination), its distal end is the head centre plus the head radius along
  that axis, and its proximal articular face lies one anatomical metatarsal length behind;
* the cuneiforms and the cuboid end one joint gap before those faces;
* the talar head sits on the neck axis (ankle centre → dimensions' head centre) so that talar
  head, navicular and medial cuneiform fill the medial column up to the first metatarsal base.

Why not the dimensions' metatarsal bases: with the head centres fixed they imply metatarsal
lengths of ~79, 87, 78, 68 and 52 mm (MT1 far too long, MT5 far too short) and a transverse
Lisfranc line, and leave no room for navicular and medial cuneiform between the talar head and
MT1. Only their direction is used; the derived bases lie 2–15 mm from them, the talar head
~2 mm behind the dimensions' point on the same neck axis, and the 5th metatarsal tuberosity
(which follows its base) ~24 mm behind the dimensions' point.

Metatarsal lengths (proximal articular surface to the distal end of the head) of an adult male
foot of about 260 mm: MT1 63, MT2 75, MT3 70, MT4 67, MT5 64 mm (plus ~6 mm of tuberosity), the
usual 2 > 3 > 4 > 5 ≈ 1 order (Gray's Anatomy 41st ed., ch. 84; Kelikian & Sarrafian,
Sarrafian's Anatomy of the Foot and Ankle 3rd ed. 2011, ch. 2). They are scaled with the foot
length. Phalanx proportions: proximal phalanx ≈ 58 % of the hallux bone length and ≈ 56 % of a
lesser toe (Sarrafian ch. 2: hallux P1 ~30 mm, P2 ~22 mm; toe 2 P1 ~24, P2 ~11, P3 ~9 mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workers.template.bone_primitives import unit
from workers.template.dimensions import REFERENCE, FootDimensions

JOINT_GAP_MM = 1.8
"""Bone-to-bone clearance at joints. Articular cartilage is 1–2 mm thick per surface in the ankle
and foot (Shepherd & Seedhom 1999, Ann Rheum Dis 58:27), so real gaps are 2–3 mm; 1.8 mm keeps the
≥ 1 mm the volume mesher needs after meshing and smoothing."""

REFERENCE_FOOT_LENGTH_MM = 262.0
METATARSAL_LENGTHS_MM = (63.0, 75.0, 70.0, 67.0, 64.0)
"""Proximal articular surface → distal end of the head, MT1..MT5 (see module docstring)."""
NAVICULAR_THICKNESS_MM = 14.0  # antero-posterior at the centre (Sarrafian ch. 2: 12–15 mm)
MEDIAL_CUNEIFORM_LENGTH_MM = 26.0  # Sarrafian ch. 2: ~24–26 mm along the medial column
TALAR_HEAD_HALF_LENGTH_MM = 9.0  # head semi-axis along the neck (head ~18 mm long)
PROXIMAL_PHALANX_FRACTION = (0.58, 0.56, 0.56, 0.57, 0.58)
TOE_TIP_INSET_MM = 5.0  # distal phalanx tip to toe tip skin (pulp + nail bed ~4–6 mm)
TOE_TIP_LIFT_MM = 1.5  # the tuft sits a little above the skin tip point


@dataclass(frozen=True)
class BoneLayout:
    """Derived joint positions (mm, foot frame). Arrays are indexed MT1..MT5 / toe 1..5."""

    metatarsal_axis: np.ndarray  # (5, 3) unit, proximal → distal
    metatarsal_head_center: np.ndarray  # (5, 3)
    metatarsal_head_radius: np.ndarray  # (5,)
    metatarsal_distal_tip: np.ndarray  # (5, 3)
    metatarsal_proximal: np.ndarray  # (5, 3) centre of the proximal articular face
    neck_axis: np.ndarray  # (3,) unit, ankle centre → talar head
    talar_head_center: np.ndarray  # (3,)
    toe_axis: np.ndarray  # (5, 3) unit, MTH centre → distal phalanx tip
    phalanx_segments: tuple[tuple[tuple[np.ndarray, np.ndarray], ...], ...]
    """Per toe, the (proximal end, distal end) of each phalanx bone, proximal first."""

    @property
    def metatarsal_lengths(self) -> np.ndarray:
        return np.linalg.norm(self.metatarsal_distal_tip - self.metatarsal_proximal, axis=1)


def compute_layout(dims: FootDimensions = REFERENCE) -> BoneLayout:
    """Joint positions of the skeleton for ``dims`` (see the module docstring for the rules)."""
    scale = dims.foot_length / REFERENCE_FOOT_LENGTH_MM
    heads = np.asarray(dims.metatarsal_head_centers, dtype=float)
    radii = np.asarray(dims.metatarsal_head_radii, dtype=float)
    bases = np.asarray(dims.metatarsal_base_centers, dtype=float)
    axes = np.array([unit(h - b) for h, b in zip(heads, bases)])
    tips = heads + radii[:, None] * axes
    proximal = tips - scale * np.asarray(METATARSAL_LENGTHS_MM)[:, None] * axes

    ankle = np.asarray(dims.ankle_joint_center, dtype=float)
    neck = unit(np.asarray(dims.talar_head_center, dtype=float) - ankle)
    # Medial column, backwards from the first metatarsal base (x coordinates).
    head_front_x = (proximal[0, 0] - scale * (MEDIAL_CUNEIFORM_LENGTH_MM + NAVICULAR_THICKNESS_MM)
                    - 3.0 * JOINT_GAP_MM)
    head_x = head_front_x - TALAR_HEAD_HALF_LENGTH_MM * scale * neck[0]
    talar_head = ankle + neck * (head_x - ankle[0]) / neck[0]

    toe_tips = np.asarray(dims.toe_tips, dtype=float)
    toe_axes, segments = [], []
    for toe in range(5):
        horizontal = unit([*(toe_tips[toe, :2] - heads[toe, :2]), 0.0])
        bone_tip = toe_tips[toe] - TOE_TIP_INSET_MM * horizontal + [0.0, 0.0, TOE_TIP_LIFT_MM]
        axis = unit(bone_tip - heads[toe])
        start = heads[toe] + (radii[toe] + JOINT_GAP_MM) * axis
        available = float(np.linalg.norm(bone_tip - start)) - JOINT_GAP_MM
        p1_end = start + PROXIMAL_PHALANX_FRACTION[toe] * available * axis
        p2_start = p1_end + JOINT_GAP_MM * axis
        toe_axes.append(axis)
        segments.append(((start, p1_end), (p2_start, bone_tip)))
    return BoneLayout(axes, heads, radii, tips, proximal, neck, talar_head,
                      np.array(toe_axes), tuple(segments))
