"""Bone surfaces of the reference template: closed, separate, and where the anatomy puts them."""

from __future__ import annotations

import time

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from workers.errors import TemplateError
from workers.template.bone_layout import JOINT_GAP_MM, compute_layout
from workers.template.bone_measures import cuboid_border_lengths_mm, frontal_wedge_widths_mm, talus_length_mm
from workers.template.bone_primitives import unit, wedge
from workers.template.bones import build_bones, simplify_surface
from workers.template.dimensions import BONE_NAMES, REFERENCE, FootDimensions
from workers.template.stats import TARGETS


@pytest.fixture(scope="module")
def built():
    start = time.perf_counter()
    bones = build_bones()
    return bones, time.perf_counter() - start


@pytest.fixture(scope="module")
def bones(built):
    return built[0]


def _sagittal_angle_deg(direction) -> float:
    d = np.asarray(direction, float)
    return float(np.degrees(np.arctan2(abs(d[2]), abs(d[0]))))


def _fit_sphere(points):
    a = np.column_stack([2 * points, np.ones(len(points))])
    sol, *_ = np.linalg.lstsq(a, (points**2).sum(1), rcond=None)
    return sol[:3], float(np.sqrt(sol[3] + sol[:3] @ sol[:3]))


def test_build_is_fast(built):
    # Issue 3 brief: all bones in at most 30 s.
    assert built[1] <= 30.0


def test_names_are_the_26_bones(bones):
    assert tuple(bones) == BONE_NAMES
    assert len(bones) == 26


@pytest.mark.parametrize("name", BONE_NAMES)
def test_each_bone_is_closed_outward_and_solid(bones, name):
    mesh = bones[name]
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0
    # Outward normals: a point just in front of a face is outside, just behind it inside.
    faces = np.random.default_rng(0).choice(len(mesh.faces), 200, replace=False)
    centre, normal = mesh.triangles_center[faces], mesh.face_normals[faces]
    assert np.mean(~mesh.contains(centre + 0.05 * normal)) > 0.97
    assert np.mean(mesh.contains(centre - 0.05 * normal)) > 0.97
    assert len(mesh.split(only_watertight=True)) == 1
    assert len(mesh.faces) <= 8_000  # simplified: a few thousand faces, not a raw marching-cubes surface


def test_total_bone_volume_is_adult_male(bones):
    # ~200–300 cm³ for an adult male foot with a distal tibia/fibula segment (issue 3 brief; the
    # 26 foot bones of a 70 kg man weigh ~0.35–0.45 kg at ~1.5–1.8 g/cm³).
    total_cm3 = sum(m.volume for m in bones.values()) / 1000.0
    assert 200.0 <= total_cm3 <= 300.0


def _closest_gap_mm(a: trimesh.Trimesh, b: trimesh.Trimesh) -> float:
    """Smallest distance between two surfaces; negative if a vertex of one lies inside the other."""
    best = np.inf
    for p, q in ((a, b), (b, a)):
        d, _ = cKDTree(q.vertices).query(p.vertices)
        near = p.vertices[d < 4.0]
        if len(near):
            best = min(best, float((-trimesh.proximity.signed_distance(q, near)).min()))
    return best


def test_bones_are_separated_by_at_least_1mm(bones):
    # The volume mesher needs non-touching surfaces (issue 3 brief: gaps >= 1 mm between bones).
    names = list(bones)
    gaps = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            lo_a, hi_a = bones[a].bounds
            lo_b, hi_b = bones[b].bounds
            if np.all(lo_a - 4.0 <= hi_b) and np.all(lo_b - 4.0 <= hi_a):
                gaps[(a, b)] = _closest_gap_mm(bones[a], bones[b])
    finite = {k: v for k, v in gaps.items() if np.isfinite(v)}
    assert len(finite) >= 30  # the joints really are close: every articulating pair is checked
    too_close = {k: round(v, 2) for k, v in finite.items() if v < 1.0}
    assert not too_close
    # Articulating pairs sit close to the designed joint gap, i.e. the joints are congruent.
    for pair in [("tibia", "talus"), ("talus", "fibula"), ("talus", "navicular"), ("talus", "calcaneus"), ("calcaneus", "cuboid"),
                 ("metatarsal_1", "proximal_phalanx_1")]:
        gap = finite.get(pair, finite.get(pair[::-1]))
        assert gap is not None and gap <= JOINT_GAP_MM + 0.6, pair


def _calcaneal_inclination_deg(calcaneus: trimesh.Trimesh) -> float:
    # Steel et al. 1980: tangent from the lowest tuberosity point to the anterior plantar calcaneus.
    v = calcaneus.vertices
    x0, x1 = v[:, 0].min(), v[:, 0].max()
    posterior = v[v[:, 0] <= x0 + (x1 - x0) / 3]
    tuberosity = posterior[np.argmin(posterior[:, 2])]
    anterior = v[v[:, 0] >= x1 - (x1 - x0) / 3]
    slopes = (anterior[:, 2] - tuberosity[2]) / (anterior[:, 0] - tuberosity[0])
    return float(np.degrees(np.arctan(slopes.min())))


def test_calcaneal_inclination_is_normal(bones):
    # Normal calcaneal inclination 20.3° ± 4.8° (Steel et al. 1980); issue 3: 15–25°.
    assert 15.0 <= _calcaneal_inclination_deg(bones["calcaneus"]) <= 25.0


def test_first_metatarsal_declination_is_normal(bones):
    # First metatarsal declination ~21° (Steel et al. 1980; Murley et al. 2009); issue 3: 18–25°.
    mesh = bones["metatarsal_1"]
    c = mesh.triangles_center
    w = mesh.area_faces
    mean = np.average(c, axis=0, weights=w)
    cov = ((c - mean) * w[:, None]).T @ (c - mean)
    axis = np.linalg.eigh(cov)[1][:, -1]
    assert 18.0 <= _sagittal_angle_deg(axis) <= 25.0


@pytest.mark.parametrize("index", range(5))
def test_metatarsal_head_centres_match_the_dimensions(bones, index):
    # Sphere fitted to the distal 5 mm of the head (independent of the landmark code).
    mesh = bones[f"metatarsal_{index + 1}"]
    axis = unit(np.asarray(REFERENCE.metatarsal_head_centers[index]) - REFERENCE.metatarsal_base_centers[index])
    t = mesh.vertices @ axis
    centre, radius = _fit_sphere(mesh.vertices[t >= t.max() - 5.0])
    assert np.linalg.norm(centre - REFERENCE.metatarsal_head_centers[index]) <= 1.5
    assert radius == pytest.approx(REFERENCE.metatarsal_head_radii[index], abs=1.5)


def test_metatarsal_lengths_are_anatomical(bones):
    # Adult metatarsal lengths ~60–80 mm, MT2 the longest (Gray's Anatomy 41st ed.; Sarrafian ch. 2).
    lengths = []
    for i in range(5):
        mesh = bones[f"metatarsal_{i + 1}"]
        axis = unit(np.asarray(REFERENCE.metatarsal_head_centers[i]) - REFERENCE.metatarsal_base_centers[i])
        t = mesh.vertices @ axis
        lengths.append(t.max() - t.min())
    assert all(58.0 <= length <= 82.0 for length in lengths), lengths
    assert int(np.argmax(lengths)) == 1


def test_malleoli_tips_are_the_lowest_leg_points(bones):
    # Lateral malleolus ~1 cm lower than the medial (Sarrafian ch. 2); tips at the dimensions' points.
    medial = bones["tibia"].vertices[np.argmin(bones["tibia"].vertices[:, 2])]
    lateral = bones["fibula"].vertices[np.argmin(bones["fibula"].vertices[:, 2])]
    assert lateral[2] < medial[2] - 5.0
    assert np.linalg.norm(medial - REFERENCE.medial_malleolus_tip) <= 1.0
    assert np.linalg.norm(lateral - REFERENCE.lateral_malleolus_tip) <= 1.0


def test_leg_bones_are_cut_at_the_cut_height(bones):
    for name in ("tibia", "fibula"):
        top = bones[name].vertices[:, 2].max()
        assert top == pytest.approx(REFERENCE.cut_height, abs=1e-3)
        cap = bones[name].vertices[bones[name].vertices[:, 2] > top - 1e-3]
        assert len(cap) >= 10  # a flat section, not a point


def test_heel_pad_room_under_the_calcaneus(bones):
    # Unloaded heel pad 18–23 mm (Prichasuk 1994; seed 004: 22.8 mm); the dimensions ask for 20 mm.
    lowest = bones["calcaneus"].vertices[:, 2].min()
    assert lowest == pytest.approx(REFERENCE.heel_pad_thickness, abs=1.0)
    posterior = bones["calcaneus"].vertices[:, 0].min()
    assert posterior == pytest.approx(REFERENCE.calcaneus_posterior[0], abs=1.0)


def test_talar_dome_under_the_plafond(bones):
    top = bones["talus"].vertices[np.argmax(bones["talus"].vertices[:, 2])]
    assert np.linalg.norm(top - REFERENCE.talar_dome_top) <= 1.5
    # The tibial plafond lies directly above the dome, one joint gap higher.
    tibia = bones["tibia"]
    hits, _, _ = tibia.ray.intersects_location(top[None] + [0, 0, 0.1], [[0.0, 0.0, 1.0]])
    assert len(hits) and hits[:, 2].min() - top[2] == pytest.approx(JOINT_GAP_MM, abs=0.6)


def test_distal_phalanx_tips_lie_inside_the_toe_tips(bones):
    # Toe tips in the dimensions are skin points; the tuft lies ~4–6 mm inside (pulp and nail bed).
    names = ["distal_phalanx_1"] + [f"middle_distal_phalanx_{i}" for i in range(2, 6)]
    for name, tip in zip(names, REFERENCE.toe_tips):
        v = bones[name].vertices
        bone_tip = v[np.argmax(v[:, 0])]
        assert 3.5 <= np.linalg.norm(bone_tip - tip) <= 7.0, name
        assert np.ptp(v[:, 2]) > 5.0  # a toe bone, not a sliver
        assert v[:, 2].min() > 4.0  # room for the toe pulp


def test_sesamoids_lie_under_the_first_metatarsal_head(bones):
    head = np.asarray(REFERENCE.metatarsal_head_centers[0])
    medial = bones["sesamoid_medial"].centroid
    lateral = bones["sesamoid_lateral"].centroid
    assert medial[1] > head[1] > lateral[1]  # either side of the crista
    for c in (medial, lateral):
        assert c[2] < head[2] - 4.0 and abs(c[0] - head[0]) < 8.0
    # MT1 is carved around them: its plantar surface is grooved, not overlapping.
    lowest = min(bones[n].vertices[:, 2].min() for n in ("sesamoid_medial", "sesamoid_lateral"))
    assert lowest == pytest.approx(head[2] - REFERENCE.metatarsal_head_radii[0], abs=1.5)


def test_medial_column_closes_between_talus_and_first_metatarsal(bones):
    # Talar head, navicular, medial cuneiform and MT1 base follow each other along the medial column.
    order = ["talus", "navicular", "medial_cuneiform", "metatarsal_1"]
    front = [bones[n].vertices[:, 0].max() for n in order]
    back = [bones[n].vertices[:, 0].min() for n in order]
    assert all(f < b_next + 6.0 for f, b_next in zip(front[:-1], back[1:]))
    assert back == sorted(back)


def test_layout_metatarsal_axes_keep_the_dimension_axes():
    layout = compute_layout()
    for i in range(5):
        expected = unit(np.asarray(REFERENCE.metatarsal_head_centers[i]) - REFERENCE.metatarsal_base_centers[i])
        assert layout.metatarsal_axis[i] @ expected == pytest.approx(1.0)


def test_degenerate_dimensions_are_a_template_error():
    bad = FootDimensions(metatarsal_base_centers=REFERENCE.metatarsal_head_centers)
    with pytest.raises(TemplateError):
        compute_layout(bad)


def test_simplify_keeps_a_closed_surface_close_to_the_input():
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=10.0)
    simple = simplify_surface(sphere, 0.1)
    assert simple.is_watertight and len(simple.faces) < len(sphere.faces) / 3
    assert simple.volume == pytest.approx(sphere.volume, rel=0.02)


def _scaled_dimensions(scale: float) -> FootDimensions:
    """The reference foot scaled about the heel origin (angles kept): a bigger or smaller subject."""
    values = {}
    for name, value in vars(REFERENCE).items():
        if name.endswith("_deg"):
            values[name] = value
        elif isinstance(value, float):
            values[name] = value * scale
        elif value and isinstance(value[0], tuple):
            values[name] = tuple(tuple(c * scale for c in point) for point in value)
        else:
            values[name] = tuple(c * scale for c in value)
    return FootDimensions(**values)


def test_builder_follows_other_dimensions():
    # build_bones takes the dimensions as input: a 6 % longer foot gives longer, still separate bones.
    dims = _scaled_dimensions(1.06)
    bones = build_bones(dims)
    assert tuple(bones) == BONE_NAMES and all(m.is_watertight for m in bones.values())
    assert bones["calcaneus"].vertices[:, 2].min() == pytest.approx(dims.heel_pad_thickness, abs=1.0)
    tip = bones["fibula"].vertices[np.argmin(bones["fibula"].vertices[:, 2])]
    assert np.linalg.norm(tip - dims.lateral_malleolus_tip) <= 1.0
    for a, b in [("talus", "navicular"), ("calcaneus", "cuboid"), ("navicular", "medial_cuneiform"),
                 ("cuboid", "metatarsal_5"), ("metatarsal_2", "proximal_phalanx_2")]:
        assert 1.0 <= _closest_gap_mm(bones[a], bones[b]) <= JOINT_GAP_MM + 0.8, (a, b)


@pytest.mark.parametrize("name", BONE_NAMES)
def test_no_feature_thinner_than_2mm(bones, name):
    # The mesher re-meshes bones at 2–8 mm edges (issue 3 brief: no features thinner than ~2 mm).
    # Thickness behind a face: distance along the inward normal to the opposite surface.
    mesh = bones[name]
    faces = np.random.default_rng(1).choice(len(mesh.faces), min(300, len(mesh.faces)), replace=False)
    origins = mesh.triangles_center[faces] - 1e-3 * mesh.face_normals[faces]
    hits, index, _ = mesh.ray.intersects_location(origins, -mesh.face_normals[faces], multiple_hits=False)
    thickness = np.linalg.norm(hits - origins[index], axis=1)
    assert len(thickness) >= 0.95 * len(faces)
    assert np.percentile(thickness, 2) >= 2.0


# --- tarsal bone shapes (issue 3: credible tarsus) ---------------------------------------------

def test_talus_length_and_volume_are_adult_male(bones):
    # Talar length (posterior process to the head, along the long axis): adult male 60.9 ± 2.8 mm,
    # female 54.4 ± 2.5 mm (3D CT, Liu et al. 2020); stats.TARGETS["talus_length_mm"]. The issue
    # puts an adult male talus at ~30–36 cm³.
    talus = bones["talus"]
    low, high = TARGETS["talus_length_mm"][:2]
    assert low <= talus_length_mm(talus) <= high
    assert 28.0 <= talus.volume / 1000.0 <= 36.0
    # Body ~40–44 mm wide across the malleolar facets (Liu et al. 2020: 43.0 ± 2.6 mm), measured
    # behind the neck so the medially turned head does not count.
    body = talus.vertices[talus.vertices[:, 0] < REFERENCE.ankle_joint_center[0] + 12.0]
    assert 36.0 <= np.ptp(body[:, 1]) <= 46.0


@pytest.mark.parametrize("name, base", [("medial_cuneiform", "plantar"), ("intermediate_cuneiform", "dorsal"),
                                        ("lateral_cuneiform", "dorsal")])
def test_cuneiforms_are_wedges_in_frontal_section(bones, name, base):
    # Sarrafian ch. 2: the intermediate and lateral cuneiforms have a broad dorsal base and a narrow
    # plantar edge (the keystones of the transverse arch); the medial one the reverse.
    plantar, dorsal = frontal_wedge_widths_mm(bones[name])
    wide, narrow = (plantar, dorsal) if base == "plantar" else (dorsal, plantar)
    assert wide >= 1.3 * narrow, (plantar, dorsal)
    assert narrow >= 4.0  # a blunt edge, not a blade (the mesher and the thickness rule need it)


def test_lateral_cuneiform_is_longer_than_the_intermediate(bones):
    # Intermediate ~16 mm, lateral ~20 mm (Sarrafian ch. 2): the second TMT joint is recessed.
    lengths = {n: np.ptp(bones[n].vertices @ unit(REFERENCE.metatarsal_head_centers[i] - np.asarray(
        REFERENCE.metatarsal_base_centers[i]))) for i, n in ((1, "intermediate_cuneiform"), (2, "lateral_cuneiform"))}
    assert lengths["lateral_cuneiform"] >= lengths["intermediate_cuneiform"] + 2.0, lengths


def test_cuboid_medial_border_is_longer_than_the_lateral(bones):
    # Sarrafian ch. 2: medial border ~30 mm, lateral ~20 mm; the calcaneal process extends the
    # medial border back under the anterior process of the calcaneus.
    medial, lateral = cuboid_border_lengths_mm(bones["cuboid"])
    assert medial >= lateral + 4.0, (medial, lateral)
    assert 25.0 <= medial <= 40.0


def test_wedge_primitive_is_an_exact_distance():
    part = wedge((0.0, 0.0, 0.0), 10.0, 3.0, 6.0, 5.0, rounding=0.0)
    points = np.array([[0.0, 0.0, 0.0], [0.0, 6.0, 5.0], [0.0, 4.5, 0.0], [0.0, 0.0, 7.0], [12.0, 0.0, 0.0],
                       [0.0, 4.0, -5.0]])
    # Centre (nearest face: the slanted side at distance 4.5·cos), corner, side, top, end, below a corner.
    side_normal = np.array([10.0, -3.0]) / np.hypot(10.0, 3.0)
    expected = [-(np.array([4.5, 0.0]) @ side_normal), 0.0, 0.0, 2.0, 2.0, 1.0 * side_normal[0]]
    assert part.sdf(points) == pytest.approx(expected, abs=1e-9)
