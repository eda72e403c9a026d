"""Measurement functions of workers.template.stats on synthetic shapes with known answers."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from schemas.landmarks import LandmarkDefinition
from workers.template import bone_measures, stats


def _box(lo, hi, subdivisions=0):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    mesh = trimesh.creation.box(extents=hi - lo)
    mesh.apply_translation((lo + hi) / 2)
    for _ in range(subdivisions):
        mesh = mesh.subdivide()
    return mesh


def _landmark(name, surface, structure, xyz):
    return LandmarkDefinition(name=name, surface=surface, type="anatomical", structure=structure,
                              definition="synthetic test point", x_mm=xyz[0], y_mm=xyz[1], z_mm=xyz[2])


def _rotated_about_y(mesh, pitch_deg):
    """Rotate so that +x tilts upwards by ``pitch_deg`` (a nose-up pitch in the sagittal plane)."""
    out = mesh.copy()
    out.apply_transform(trimesh.transformations.rotation_matrix(np.radians(-pitch_deg), [0, 1, 0]))
    return out


def test_foot_length_is_extent_along_x():
    assert stats.foot_length_mm(_box((-3, -40, 0), (259, 40, 120)).vertices) == pytest.approx(262.0)


@pytest.mark.parametrize("offset_mm", [0.0, 30.0])
def test_ball_width_is_the_chord_of_the_section_along_the_head_line(offset_mm):
    # A vertical cylinder of radius 50: a vertical plane at distance d from its axis cuts a
    # chord 2 sqrt(R² − d²) long; the head line is oblique (not along y) on purpose.
    radius = 50.0
    skin = trimesh.creation.cylinder(radius=radius, height=80.0, sections=720)
    direction = np.array([20.0, 50.0, 0.0]) / np.linalg.norm([20.0, 50.0])
    shift = offset_mm * np.array([direction[1], -direction[0], 0.0])
    mth1, mth5 = shift + 0.6 * 50 * direction, shift - 0.4 * 50 * direction
    expected = 2 * np.sqrt(radius**2 - offset_mm**2)
    assert stats.ball_width_mm(skin, mth1 + [0, 0, 5], mth5 + [0, 0, 15]) == pytest.approx(expected, abs=0.05)


def test_heel_width_only_looks_at_the_posterior_quarter():
    # A prism whose half-width grows 20 + 0.2 x: at 25 % of its 250 mm length (x = 62.5) the
    # width is 65 mm, while the widest skin overall is 140 mm at the front.
    corners = [(x, s * (20 + 0.2 * x), z) for x in (0, 250) for s in (-1, 1) for z in (0, 100)]
    skin = trimesh.convex.convex_hull(np.array(corners, float))
    assert stats.heel_width_mm(skin) == pytest.approx(65.0, abs=1e-6)


def test_clip_segments_cuts_crossing_segments_at_the_limit():
    segments = np.array([[[0, 0, 0], [10, 10, 0]], [[20, 0, 0], [30, 0, 0]], [[1, 1, 1], [2, 2, 2]]], float)
    clipped = stats.clip_segments_below(segments, axis=0, limit=5.0)
    assert len(clipped) == 2
    assert clipped.reshape(-1, 3)[:, 0].max() == pytest.approx(5.0)
    assert [5.0, 5.0, 0.0] in clipped.reshape(-1, 3).tolist()


def test_malleolus_heights_are_the_lowest_points_of_tibia_and_fibula():
    tibia, fibula = _box((40, 0, 74), (80, 30, 150)), _box((40, -35, 62), (60, -20, 150))
    medial, lateral = stats.malleolus_tip_heights_mm(tibia, fibula)
    assert (medial, lateral) == pytest.approx((74.0, 62.0))


def test_vertical_tissue_thickness_reads_the_skin_below_the_point():
    # seed 004: unloaded heel pad 22.8 mm; a box skin from z = 0 and a point 22.8 mm up.
    skin = _box((0, -40, 0), (260, 40, 150))
    assert stats.vertical_tissue_thickness_mm(skin, (30, 0, 22.8)) == pytest.approx(22.8)
    with pytest.raises(ValueError):
        stats.vertical_tissue_thickness_mm(skin, (500, 0, 22.8))  # not above the skin


@pytest.mark.parametrize("pitch_deg", [12.0, 20.0, 27.5])
def test_calcaneal_inclination_of_a_pitched_box(pitch_deg):
    calcaneus = _rotated_about_y(_box((0, -20, 0), (80, 20, 40), subdivisions=2), pitch_deg)
    angle, tuberosity, anterior = stats.calcaneal_inclination_deg(calcaneus)
    assert angle == pytest.approx(pitch_deg, abs=1e-6)
    assert tuberosity[0] < anterior[0]


def test_calcaneal_inclination_uses_the_plantar_tangent_not_the_lowest_anterior_point():
    # A pitched box with a plantar notch under its middle: the tangent from the tuberosity still
    # touches the anterior-inferior corner, so the notch must not change the angle.
    body = _rotated_about_y(_box((0, -20, 0), (80, 20, 40), subdivisions=3), 20.0)
    lowered = body.vertices.copy()
    middle = (lowered[:, 0] > 30) & (lowered[:, 0] < 50) & (lowered[:, 2] < lowered[:, 2].min() + 30)
    lowered[middle, 2] += 3.0  # a concavity of the plantar surface, as between the tubercles
    angle, _, _ = stats.calcaneal_inclination_deg(trimesh.Trimesh(lowered, body.faces, process=False))
    assert angle == pytest.approx(20.0, abs=1e-6)


def test_metatarsal_declination_of_a_tilted_cylinder_in_sagittal_projection():
    # Axis declined 21° in the x–z projection and also angled medially (y component), as MT1 is.
    axis = np.array([np.cos(np.radians(21)), 0.3, -np.sin(np.radians(21))])
    cylinder = trimesh.creation.cylinder(radius=7.0, height=62.0, sections=64)
    cylinder.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], axis / np.linalg.norm(axis)))
    assert stats.metatarsal_declination_deg(cylinder) == pytest.approx(21.0, abs=0.01)


def test_distal_part_keeps_the_far_end_of_the_long_axis():
    bone = _box((100, -5, 20), (160, 5, 30), subdivisions=3)
    distal = stats.distal_part(bone, 0.25)
    assert distal[:, 0].min() >= 145.0 - 1e-9 and distal[:, 0].max() == pytest.approx(160.0)


def test_volume_and_mass_of_a_litre_box():
    result = stats.volume_and_mass(_box((0, 0, 0), (100, 100, 100)))
    assert result["volume_cm3"] == pytest.approx(1000.0)
    assert (result["mass_min_kg"], result["mass_max_kg"]) == pytest.approx((1.05, 1.10))


def test_landmark_audit_counts_and_distances():
    skin = _box((0, -50, 0), (200, 50, 100))
    bone = _box((50, -10, 20), (90, 10, 40))
    landmarks = [
        _landmark("heel_point", "skin", "skin", (0.0, 0.0, 30.0)),
        _landmark("dorsum_point", "skin", "skin", (100.0, 0.0, 100.3)),  # 0.3 mm off the skin
        _landmark("bone_centre", "bone", "calcaneus", (70.0, 0.0, 30.0)),  # inside: 0
        _landmark("bone_tip", "bone", "calcaneus", (91.0, 0.0, 30.0)),  # 1 mm outside
        _landmark("bone_tip", "bone", "nowhere", (0.0, 0.0, 0.0)),
    ]
    audit = stats.landmark_audit(landmarks, skin, {"calcaneus": bone})
    assert (audit["skin_landmark_count"], audit["bone_landmark_count"]) == (2, 3)
    assert audit["skin_landmark_max_distance_mm"] == pytest.approx(0.3, abs=1e-6)
    assert audit["skin_landmark_worst"] == "dorsum_point"
    assert audit["bone_landmark_max_outside_mm"] == pytest.approx(1.0, abs=1e-6)
    assert not audit["unique_landmark_names"] and audit["duplicate_landmark_names"] == ["bone_tip"]
    assert audit["landmarks_on_unknown_structure"] == ["bone_tip"]


def test_tissue_element_counts_flag_elements_without_a_set():
    result = stats.tissue_element_counts(np.array([0, 0, 1, 2, 5, -1]), ["fat", "skin", "heel_pad"])
    assert result["elements_per_tissue"] == {"fat": 2, "skin": 1, "heel_pad": 1}
    assert result["elements_without_tissue"] == 2


def test_plantar_region_stats_coverage_of_the_sole():
    skin = _box((0, -50, 0), (200, 50, 80), subdivisions=3)
    centres = skin.triangles_center
    sole = np.flatnonzero(skin.face_normals[:, 2] < -0.99)
    heel = sole[centres[sole, 0] < 50]
    fore = sole[centres[sole, 0] >= 100]
    full = stats.plantar_region_stats(skin.vertices, skin.faces, {"heel": heel, "rest": np.setdiff1d(sole, heel)})
    assert full["contact_area_mm2"] == pytest.approx(200 * 100)
    assert full["contact_area_coverage"] == pytest.approx(1.0)
    assert full["regions"]["heel"]["area_mm2"] == pytest.approx(50 * 100)
    partial = stats.plantar_region_stats(skin.vertices, skin.faces, {"heel": heel, "fore": fore, "both": heel})
    assert partial["contact_area_uncovered_mm2"] == pytest.approx(50 * 100)
    assert partial["contact_area_coverage"] == pytest.approx(0.75)
    assert partial["faces_in_several_regions"] == len(heel)


def test_ligament_ratio_uses_the_measured_path_length():
    band = SimpleNamespace(name="band", points=np.array([[0, 0, 0], [3, 4, 0], [3, 4, 12]], float),
                           reference_length_mm=10.0)
    tendon = SimpleNamespace(name="achilles", points=np.zeros((2, 3)), reference_length_mm=None)
    assert stats.ligament_length_ratios([band, tendon]) == {"band": pytest.approx(1.7)}


def test_check_figures_flags_values_out_of_range_and_missing():
    checks = stats.check_figures({"foot_length_mm": 262.0, "ball_width_mm": 110.0})
    assert checks["foot_length_mm"]["pass"] and not checks["ball_width_mm"]["pass"]
    assert checks["heel_width_mm"]["value"] is None and not checks["heel_width_mm"]["pass"]


def test_find_landmark_prefers_the_requested_surface():
    landmarks = [_landmark("navicular_tuberosity", "bone", "navicular", (108, 30, 42)),
                 _landmark("navicular_tuberosity_skin", "skin", "skin", (108, 36, 42))]
    assert stats.find_landmark(landmarks, "navicular", "tuberosity", surface="skin").name == "navicular_tuberosity_skin"
    assert stats.find_landmark(landmarks, "cuboid") is None


def test_bone_clearances_measure_skin_cover_and_joint_gaps():
    skin = _box((0, -50, 0), (200, 50, 100))
    bones = {"a": _box((20, -10, 20), (60, 10, 40), 1), "b": _box((62.5, -10, 20), (100, 10, 40), 1),
             "c": _box((150, -10, 90), (210, -5, 95), 1)}  # pokes 10 mm out of the skin's front
    result = stats.bone_clearances(skin, bones)
    assert result["min_joint_gap_mm"] == pytest.approx(2.5)
    assert result["tightest_joint_bone"] in ("a", "b")
    assert result["min_bone_to_skin_mm"] == pytest.approx(-10.0)  # the vertices at x = 210
    assert result["bone_vertices_outside_skin"] > 0
    overlapping = stats.bone_clearances(skin, {"a": bones["a"], "b": _box((58, -10, 20), (100, 10, 40), 1)})
    assert overlapping["min_joint_gap_mm"] == pytest.approx(-2.0)  # 2 mm of interpenetration


# --- tarsal bone measures (workers.template.bone_measures) -------------------------------------

def _prism(section_yz, length):
    """Convex prism along x (0..length) over a (y, z) polygon."""
    points = [(x, y, z) for x in (0.0, length) for y, z in section_yz]
    return trimesh.convex.convex_hull(np.array(points, float))


def test_talus_length_is_measured_along_the_long_axis_not_the_box():
    box = _box((0, 0, 0), (60, 24, 20))
    box.apply_transform(trimesh.transformations.rotation_matrix(np.radians(25), [0, 0, 1]))
    assert np.ptp(box.vertices[:, 0]) > 62.0  # the axis-aligned extent would be too long
    assert bone_measures.talus_length_mm(box) == pytest.approx(60.0, abs=1e-6)


def test_frontal_wedge_widths_read_the_trapezoid():
    # Base dorsal: 16 mm wide at the top (z = 20), 6 mm at the bottom; widths at 20 % and 80 % height.
    wedge = _prism([(-3, 0), (3, 0), (8, 20), (-8, 20)], 18.0)
    plantar, dorsal = bone_measures.frontal_wedge_widths_mm(wedge)
    assert plantar == pytest.approx(8.0) and dorsal == pytest.approx(14.0)
    flipped = wedge.copy()
    flipped.vertices[:, 2] *= -1.0
    flipped.invert()
    assert bone_measures.frontal_wedge_widths_mm(flipped) == pytest.approx((14.0, 8.0))


def test_cuboid_borders_follow_the_bone_not_the_foot_axis():
    # Seen from above a trapezoid: medial border (y = +10) 40 mm, lateral (y = -10) 28 mm, 15 mm high,
    # turned 30° laterally as a cuboid points antero-laterally.
    outline = [(0, 10), (40, 10), (34, -10), (6, -10)]
    points = np.array([(x, y, z) for x, y in outline for z in (0.0, 15.0)], float)
    cuboid = trimesh.convex.convex_hull(points).subdivide().subdivide().subdivide()  # area-weighted PCA needs faces
    cuboid.apply_transform(trimesh.transformations.rotation_matrix(np.radians(-30), [0, 0, 1]))
    medial, lateral = bone_measures.cuboid_border_lengths_mm(cuboid)
    # The lateral slab (4 mm of the 20 mm width) reaches where the oblique faces are 30.4 mm apart.
    assert medial == pytest.approx(40.0, abs=0.5) and 28.0 <= lateral <= 30.5
