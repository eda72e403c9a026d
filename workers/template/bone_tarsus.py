"""Shapes of the seven tarsal bones.

Each bone is a few primitives placed relative to the key points of the dimensions and the derived
:class:`~workers.template.bone_layout.BoneLayout`; the articular surfaces are not modelled here:
neighbouring shapes overlap a little at their joints and :mod:`workers.template.bones` carves the
lower-priority bone with the higher-priority one dilated by the joint gap, which makes the two
joint surfaces congruent (talar head → navicular cup, talar body → calcaneal facets, ...).

Sizes (adult male, Kelikian & Sarrafian, Sarrafian's Anatomy of the Foot and Ankle 3rd ed. 2011,
ch. 2; Gray's Anatomy 41st ed., ch. 84):

* talus: ~60 mm long from the posterior process to the head along its long axis and ~43 mm wide
  across the malleolar facets (adult male 60.9 ± 2.8 and 43.0 ± 2.6 mm, 3D CT, Liu et al. 2020,
  J Jilin Univ Med Ed 46:102); trochlea ~28 mm wide and ~30 mm long, head ~26 mm wide and ~21 mm
  high; neck directed ~20° medially and ~20° plantarwards;
* calcaneus: ~80 mm long, ~40 mm wide at the tuberosity, ~40–45 mm high at the tuberosity; the
  medial process of the tuberosity is its plantar-most point; sustentaculum tali a medial shelf
  ~20 mm long under the talar neck; peroneal (trochlear) process on the lateral wall;
* navicular: boat-shaped, ~36 mm wide, 12–15 mm thick, tuberosity plantar-medial;
* cuboid: roughly pyramidal, medial border ~30 mm, lateral ~20 mm (distal face turned
  antero-laterally to the fourth and fifth metatarsals), ~25 mm wide and high; plantar tuberosity
  with the peroneus longus groove in front of it, calcaneal process under the calcaneus;
* cuneiforms: wedges in frontal section; medial ~24 mm long and ~30 mm high (base plantar, distal
  face kidney-shaped for the first metatarsal), intermediate ~16 mm long, lateral ~20 mm long (both
  with the base dorsal, forming the transverse arch; the short intermediate recesses the second
  tarsometatarsal joint).

Wedges are the rounded trapezoidal prisms of :func:`~workers.template.bone_primitives.wedge`.
"""

from __future__ import annotations

import numpy as np

from workers.template.bone_layout import JOINT_GAP_MM, TALAR_HEAD_HALF_LENGTH_MM, BoneLayout
from workers.template.bone_primitives import BoneShape, cone, ellipsoid, frame_from_axis, rounded_box, unit, wedge
from workers.template.dimensions import FootDimensions

_CLEAR = JOINT_GAP_MM + 0.4  # distal tarsal faces stop this far before the metatarsal faces


def _p(point) -> np.ndarray:
    return np.asarray(point, dtype=float)


def talus_shape(dims: FootDimensions, layout: BoneLayout) -> BoneShape:
    """Talus: trochlea under the dome point, body between the malleoli, neck and head on the neck axis.

    The body is kept short behind the ankle axis (posterior process tip ~19 mm behind it) and the
    parts are sized so that the bone is ~60 mm long and ~40 mm wide, an adult male talus (see the
    module docstring); the head is where the medial column of the layout puts it.
    """
    ankle, dome = _p(dims.ankle_joint_center), _p(dims.talar_dome_top)
    head = layout.talar_head_center
    neck_frame = frame_from_axis(layout.neck_axis)
    parts = [
        # Trochlea: its top is the dome point; ~30 mm long (AP), ~28 mm wide.
        ellipsoid(dome - [0.0, 0.0, 12.0], (15.0, 14.0, 12.0)),
        # Body between the malleoli, down to the posterior calcaneal facet.
        ellipsoid(ankle + [0.5, -1.0, -6.5], (14.5, 15.5, 12.0)),
        # Medial wall: the comma-shaped facet for the medial malleolus.
        ellipsoid(ankle + [3.0, 11.0, -1.0], (12.0, 8.0, 8.5)),
        # Lateral wall: the triangular facet for the lateral malleolus, larger and reaching lower.
        ellipsoid(ankle + [2.0, -14.5, -5.0], (11.0, 8.0, 10.0)),
        # Lateral process, below and in front of the lateral malleolus tip.
        ellipsoid(ankle + [0.0, -15.0, -13.0], (8.0, 5.5, 6.5)),
        # Posterior process (lateral tubercle), ~17 mm behind the ankle axis.
        cone(ankle + [-8.0, -2.0, -8.0], ankle + [-13.5, -2.5, -10.5], 5.5, 4.0),
        # Neck: from the front of the body to the head, narrower than both.
        cone(ankle + 0.4 * (head - ankle), head - 4.0 * layout.neck_axis, 10.0, 9.5),
        # Head: ~26 mm wide, ~21 mm high, ~18 mm along the neck.
        ellipsoid(head, (TALAR_HEAD_HALF_LENGTH_MM, 13.0, 10.5), rotation=neck_frame),
    ]
    return BoneShape("talus", parts, blend_mm=5.0)


def calcaneus_shape(dims: FootDimensions, layout: BoneLayout) -> BoneShape:
    """Calcaneus: tuberosity with medial/lateral processes, body rising at the calcaneal inclination,
    anterior process to the cuboid, posterior facet under the talus, sustentaculum, peroneal trochlea."""
    posterior = _p(dims.calcaneus_posterior)
    plantar = _p(dims.calcaneus_tuberosity_plantar)
    anterior = _p(dims.calcaneus_anterior_inferior)
    ankle = _p(dims.ankle_joint_center)
    tuberosity_semi = (15.0, 17.0, 16.5)
    tuberosity = posterior + [tuberosity_semi[0], 0.0, 0.0]
    front = anterior + [-4.0, 1.0, 7.0]
    body_axis = front - tuberosity
    body_half_length = 0.5 * float(np.linalg.norm(body_axis))
    parts = [
        # Tuberosity: its back is the most posterior point.
        ellipsoid(tuberosity, tuberosity_semi),
        # Medial process: the plantar-most point, on which the heel pad rests.
        ellipsoid(plantar + [0.0, 2.0, 7.2], (10.0, 9.0, 6.0)),
        # Lateral process, smaller and higher.
        ellipsoid(plantar + [3.0, -13.0, 8.0], (9.0, 7.0, 6.0)),
        # Body: a block with flat medial and lateral walls, its plantar face above the line from
        # the processes to the anterior tubercle (the concave plantar outline of a lateral radiograph).
        rounded_box(0.5 * (tuberosity + front) + [-3.0, 0.0, 2.0], (body_half_length - 3.0, 12.5, 10.5), rounding=6.0,
                    rotation=frame_from_axis(body_axis)),
        # Anterior process: its plantar-anterior corner is the anterior-inferior point.
        ellipsoid(front, (8.0, 11.0, 7.5)),
        # Anteromedial corner under the talar head (anterior facet), close to the navicular: the
        # calcaneal attachment of the spring ligament.
        ellipsoid(anterior + [-2.0, 15.0, 7.0], (8.0, 7.0, 5.0)),
        # Thalamus (posterior facet region) under the talar body.
        ellipsoid(ankle + [-6.0, -5.0, -26.0], (17.0, 15.0, 9.0)),
        # Sustentaculum tali: medial shelf under the talar neck.
        ellipsoid(ankle + [12.0, 15.0, -23.0], (10.0, 9.0, 4.5)),
        # Peroneal (trochlear) process on the lateral wall.
        ellipsoid(anterior + [-30.0, -7.0, -3.0], (5.0, 3.5, 3.0)),
    ]
    return BoneShape("calcaneus", parts, blend_mm=6.0)


def navicular_shape(dims: FootDimensions, layout: BoneLayout) -> BoneShape:
    """Navicular: a curved plate in front of the talar head, long axis tilted medial-down, with its
    tuberosity reaching the dimensions' navicular tuberosity point."""
    head = layout.talar_head_center
    center = head + 17.0 * layout.neck_axis + [0.0, -4.0, -3.0]
    x = unit([1.0, 0.15, -0.1])
    tilt = np.radians(20.0)  # the medial end is lower (Sarrafian ch. 2)
    y = unit(np.array([0.0, np.cos(tilt), -np.sin(tilt)]) - x * (x @ [0.0, np.cos(tilt), -np.sin(tilt)]))
    rot = np.column_stack([x, y, np.cross(x, y)])
    tuberosity = _p(dims.navicular_tuberosity)
    tip_direction = unit([-0.3, 0.6, -0.75])  # the tuberosity points posteromedially and down
    parts = [
        ellipsoid(center, (7.5, 17.0, 11.0), rotation=rot),
        ellipsoid(tuberosity - 5.5 * tip_direction, (5.5, 5.5, 5.5)),
    ]
    return BoneShape("navicular", parts, blend_mm=4.0)


CUBOID_OVERLAP_MM = 2.0  # reach of the raw cuboid block into the calcaneus (carved away)
CUBOID_ROLL_DEG = 20.0
"""The cuboid's dorsal face slopes down laterally, continuing the transverse arch from the cuneiforms
to the fourth and fifth metatarsal bases (Sarrafian ch. 2)."""


def roll(rotation: np.ndarray, degrees: float) -> np.ndarray:
    """``rotation`` turned about its own first (long) axis so its third (dorsal) axis tips laterally (-y)."""
    t = np.radians(degrees)
    x, y, z = rotation.T
    return np.column_stack([x, np.cos(t) * y + np.sin(t) * z, np.cos(t) * z - np.sin(t) * y])


CUBOID_HALF_WIDTH_MM, CUBOID_HALF_HEIGHT_MM = 11.5, 8.5  # ~25 mm wide, ~20 mm high with the tuberosity
CUBOID_DROP_MM = 3.5  # the cuboid sits this far below the line from the calcaneal front to the MT4/5 face
CUBOID_TUBEROSITY_SEMI_AXES_MM = (12.0, 4.0, 3.5)  # along the groove, across, plantar-dorsal
CUBOID_BORDER_DIFFERENCE_MM = 12.0
"""Medial minus lateral border length of the raw wedge: ~30 against ~20 mm on the bone (Sarrafian
ch. 2), the cuboid tapering laterally so that its calcaneal and metatarsal faces converge towards
the lateral border; rounding and the calcaneal carving leave ~7 mm of the difference."""


def cuboid_shape(dims: FootDimensions, layout: BoneLayout) -> BoneShape:
    """Cuboid: a wedge, seen from above, with its long border medial, its distal face facing the fourth
    and fifth metatarsal bases; on its plantar face the tuberosity (an oblique ridge) with the groove
    for the peroneus longus tendon in front of it, and the calcaneal process at its postero-medial
    plantar corner reaching back under the anterior process of the calcaneus (Sarrafian ch. 2)."""
    p4, p5 = layout.metatarsal_proximal[3], layout.metatarsal_proximal[4]
    face_mid = 0.5 * (p4 + p5)
    facing = unit(np.cross(p5 - p4, [0.0, 0.0, 1.0]))  # horizontal normal of the distal face
    if facing[0] < 0:
        facing = -facing
    # The lateral column descends from the calcaneo-cuboid joint to the metatarsal bases, so the
    # bone pitches down along the line from the calcaneal anterior process to the distal face.
    calcaneal_front = np.asarray(dims.calcaneus_anterior_inferior, float) + [4.0, 0.0, 7.0]
    run = face_mid - calcaneal_front
    slope = run[2] / np.linalg.norm(run[:2])
    along = unit(facing + [0.0, 0.0, slope])
    rot = roll(frame_from_axis(along), CUBOID_ROLL_DEG)
    x, y, z = rot.T  # distal, medial, dorsal
    # From one joint gap before the metatarsals back into the calcaneal anterior process, so the
    # calcaneus carves a congruent calcaneo-cuboid joint whatever the foot's proportions; the
    # medial border is longer by CUBOID_BORDER_DIFFERENCE_MM, its extra length reaching under the
    # anterior process (the calcaneal process), the lateral one shorter where the calcaneal front
    # recedes laterally.
    span = float(run @ along) - _CLEAR
    half_width, half_height = CUBOID_HALF_WIDTH_MM, CUBOID_HALF_HEIGHT_MM
    mid = 0.5 * span + CUBOID_OVERLAP_MM
    lateral_half = mid - 0.375 * CUBOID_BORDER_DIFFERENCE_MM
    medial_half = mid + 0.125 * CUBOID_BORDER_DIFFERENCE_MM
    # The trapezoid's borders lean by theta so that its distal side is square to ``along``.
    theta = np.arctan2(medial_half - lateral_half, 2.0 * half_width)
    u = np.cos(theta) * x + np.sin(theta) * y  # along the borders
    v = np.cos(theta) * y - np.sin(theta) * x  # across them, medially
    distal_mid = face_mid - _CLEAR * along - [0.0, 0.0, CUBOID_DROP_MM]
    center = distal_mid - mid * u
    wedge_rot = np.column_stack([z, u, v])  # prism along the dorsal axis, trapezoid in (u, v)
    plantar = center - half_height * z
    # Peroneal groove: runs from the lateral border forwards and medially (Sarrafian ch. 2).
    groove = unit(0.6 * x + v)
    groove_mid = plantar + 3.0 * x - 1.0 * v - 0.8 * z
    ridge_mid = plantar - 5.0 * x + 1.0 * v
    parts = [
        wedge(center, half_height, lateral_half, medial_half, half_width, rounding=4.0, rotation=wedge_rot),
        # Tuberosity: the oblique plantar ridge behind the groove.
        ellipsoid(ridge_mid, CUBOID_TUBEROSITY_SEMI_AXES_MM, rotation=frame_from_axis(groove, up=z)),
        # Calcaneal process: the postero-medial plantar corner, under the calcaneal anterior process.
        ellipsoid(center - (medial_half - 4.0) * u + 0.6 * half_width * v - 5.0 * z, (6.0, 5.0, 4.0), rotation=rot),
    ]
    cuts = [cone(groove_mid - 16.0 * groove, groove_mid + 16.0 * groove, 3.0, 3.0)]
    return BoneShape("cuboid", parts, blend_mm=3.0, cuts=cuts)


# Cuneiforms: metatarsal index, length, plantar and dorsal half-widths, half-height, lateral and
# vertical shift (mm) of the wedge relative to its metatarsal face centre (medial +, dorsal +).
CUNEIFORMS = {
    "medial_cuneiform": (0, 28.0, 9.5, 5.0, 15.5, 1.0, -1.5),  # wedge with its base plantar
    "intermediate_cuneiform": (1, 20.0, 2.6, 7.5, 11.5, 1.5, -1.0),  # wedges with the base dorsal:
    "lateral_cuneiform": (2, 24.0, 3.0, 8.0, 11.5, 2.0, -2.5),  # the keystones of the transverse arch
}
"""Lengths include ~3 mm that overlap the navicular and are carved away at the naviculo-cuneiform
joint; the lateral cuneiform is ~4 mm longer than the intermediate, whose short length recesses the
second tarsometatarsal joint between the medial and lateral cuneiforms (the mortise of the MT2
base; Sarrafian ch. 2: intermediate ~16 mm, lateral ~20 mm, medial ~24–26 mm)."""

MEDIAL_CUNEIFORM_NOTCH_DEPTH_MM = 2.0
"""Depth of the concave lateral border of the medial cuneiform's distal face, which makes that face
kidney-shaped (reniform, hilum lateral) like the base of the first metatarsal (Sarrafian ch. 2)."""


def cuneiform_shapes(dims: FootDimensions, layout: BoneLayout) -> dict[str, BoneShape]:
    """The three cuneiforms, each ending one gap before its metatarsal base; each is a rounded wedge
    in frontal section (base dorsal for the intermediate and lateral, plantar for the medial)."""
    shapes = {}
    for name, (mt, length, plantar_half, dorsal_half, half_height, shift_y, shift_z) in CUNEIFORMS.items():
        axis = layout.metatarsal_axis[mt].copy()
        axis[2] *= 0.3  # the cuneiforms lie flatter than the declined metatarsals
        rot = frame_from_axis(axis)
        face = layout.metatarsal_proximal[mt] - _CLEAR * layout.metatarsal_axis[mt]
        center = face - 0.5 * length * rot[:, 0] + [0.0, shift_y, shift_z]
        up, medial = rot[:, 2], rot[:, 1]
        parts = [wedge(center, 0.5 * length, plantar_half, dorsal_half, half_height, rounding=2.8, rotation=rot)]
        cuts = []
        if name == "medial_cuneiform":
            # Convex medial surface, and the plantar-medial tubercle (tibialis anterior and posterior).
            parts.append(ellipsoid(center + 0.3 * plantar_half * medial - 0.1 * half_height * up,
                                   (0.42 * length, 0.7 * plantar_half, 0.8 * half_height), rotation=rot))
            parts.append(ellipsoid(center - 0.15 * length * rot[:, 0] + 0.5 * plantar_half * medial
                                   - 0.65 * half_height * up, (6.0, 4.5, 4.0), rotation=rot))
            # Notch of the lateral border of the distal face, a little above mid-height: the cut
            # ellipsoid's medial side reaches the notch depth into the bone's lateral wall there.
            wall = 0.5 * (plantar_half + dorsal_half)
            notch = (face - 2.0 * rot[:, 0] - (wall + 4.0 - MEDIAL_CUNEIFORM_NOTCH_DEPTH_MM) * medial
                     + [0.0, shift_y, shift_z] + 2.0 * up)
            cuts.append(ellipsoid(notch, (7.0, 4.0, 6.0), rotation=rot))
        else:
            # The dorsal surface is convex from side to side (the dorsum of the midfoot).
            parts.append(ellipsoid(center + 0.45 * half_height * up,
                                   (0.42 * length, 0.92 * dorsal_half, 0.45 * half_height), rotation=rot))
        shapes[name] = BoneShape(name, parts, blend_mm=4.0, cuts=cuts)
    return shapes
