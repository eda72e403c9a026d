"""Anthropometric and mesh figures of a foot model, checked against the targets of issue 3.

Every measurement is a plain function of meshes or arrays in the foot frame (mm, right foot, z up
from the ground plane, x heel → second toe, y medial; DESIGN.md), so it can be tested on
synthetic shapes with a known answer and reused on personalised models. :func:`template_stats`
applies them to a :class:`~workers.template.model.TemplateModel` and adds, for each figure, its
target range and a pass flag.

Radiographic angles (calcaneal inclination, first metatarsal declination) are measured in the
sagittal (x–z) projection, because the normal ranges they are compared with come from lateral
weight-bearing radiographs (Steel et al. 1980, Foot Ankle 1:151; Murley et al. 2009,
J Foot Ankle Res 2:22).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import trimesh

from workers.template.bone_measures import cuboid_border_lengths_mm, frontal_wedge_widths_mm, talus_length_mm
from workers.template.quality import quality_summary

SOFT_TISSUE_DENSITY_G_PER_CM3 = (1.05, 1.10)
"""Whole-segment density range of the foot (Dempster 1955 via Winter 2009, Biomechanics and Motor
Control of Human Movement, Table 4.1: foot 1.10 g/cm³; soft tissue alone ~1.05 g/cm³)."""

UP = np.array([0.0, 0.0, 1.0])


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------

def plane_section(mesh: trimesh.Trimesh, origin: Sequence[float], normal: Sequence[float]) -> np.ndarray:
    """Segments ``(n, 2, 3)`` where the plane through ``origin`` with ``normal`` cuts ``mesh``."""
    segments = trimesh.intersections.mesh_plane(mesh, np.asarray(normal, float), np.asarray(origin, float))
    return np.asarray(segments, dtype=float).reshape(-1, 2, 3)


def clip_segments_below(segments: np.ndarray, axis: int, limit: float) -> np.ndarray:
    """Keep the parts of ``segments`` whose coordinate ``axis`` is at most ``limit``.

    Segments crossing the limit are cut there (linear interpolation), so extremes measured on the
    clipped set are exact up to the limit rather than snapped to the nearest whole segment.
    """
    a, b = segments[:, 0], segments[:, 1]
    inside_a, inside_b = a[:, axis] <= limit, b[:, axis] <= limit
    keep = inside_a & inside_b
    crossing = inside_a ^ inside_b
    pieces = [segments[keep]]
    if crossing.any():
        ca, cb = a[crossing], b[crossing]
        t = (limit - ca[:, axis]) / (cb[:, axis] - ca[:, axis])
        cut = ca + t[:, None] * (cb - ca)
        inner = np.where(inside_a[crossing][:, None], ca, cb)
        pieces.append(np.stack([inner, cut], axis=1))
    return np.concatenate(pieces, axis=0)


def principal_axis(points: np.ndarray, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and unit direction of largest variance of ``points`` (weighted PCA).

    The direction is oriented towards +x so a long bone's axis points distally in the foot frame.
    """
    w = np.ones(len(points)) if weights is None else np.asarray(weights, float)
    centroid = (points * w[:, None]).sum(axis=0) / w.sum()
    centred = points - centroid
    covariance = (centred * w[:, None]).T @ centred / w.sum()
    eigenvalues, eigenvectors = np.linalg.eigh(covariance)
    axis = eigenvectors[:, np.argmax(eigenvalues)]
    return centroid, axis if axis[0] >= 0 else -axis


def surface_principal_axis(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Principal axis of a surface, weighting face centroids by area.

    Area weighting makes the axis independent of how densely each part of the surface happens to be
    tessellated (a finely meshed head would otherwise pull a vertex PCA towards itself).
    """
    return principal_axis(mesh.triangles_center, mesh.area_faces)


def sagittal_angle_deg(direction: Sequence[float]) -> float:
    """Angle (°, ≥ 0) between a direction projected on the sagittal x–z plane and the ground."""
    dx, _, dz = np.asarray(direction, float)
    return float(np.degrees(np.arctan2(abs(dz), abs(dx))))


def distal_part(mesh: trimesh.Trimesh, fraction: float = 0.25) -> np.ndarray:
    """Vertices of a long bone within the distal ``fraction`` of its length along its long axis."""
    centroid, axis = surface_principal_axis(mesh)
    t = (mesh.vertices - centroid) @ axis
    return mesh.vertices[t >= t.max() - fraction * (t.max() - t.min())]


def lowest_point(points: np.ndarray) -> np.ndarray:
    """The point with the smallest z (the plantar-most point of a bone)."""
    return np.asarray(points[np.argmin(points[:, 2])], float)


# --------------------------------------------------------------------------------------------
# Lengths, widths, heights
# --------------------------------------------------------------------------------------------

def foot_length_mm(skin_vertices: np.ndarray) -> float:
    """Heel-to-toe length: extent of the skin along x (the foot axis, heel → second toe)."""
    return float(np.ptp(skin_vertices[:, 0]))


def ball_width_mm(skin: trimesh.Trimesh, mth1_center: Sequence[float], mth5_center: Sequence[float]) -> float:
    """Forefoot width across the line of the metatarsal heads (MTH1 medial to MTH5 lateral skin).

    The skin is cut by the vertical plane containing the line through the first and fifth
    metatarsal head centres; the width is the extent of that section along the line, as a
    foot-measuring device spanning the ball obliquely reads it (Hawes & Sovak 1994, Ergonomics
    37:1213, "ball width").
    """
    p1, p5 = np.asarray(mth1_center, float), np.asarray(mth5_center, float)
    along = p1 - p5
    along[2] = 0.0
    along /= np.linalg.norm(along)
    section = plane_section(skin, p5, np.cross(along, UP)).reshape(-1, 3)
    if len(section) == 0:
        raise ValueError("the plane through the metatarsal heads does not cut the skin")
    t = (section - p5) @ along
    return float(t.max() - t.min())


def heel_width_mm(skin: trimesh.Trimesh, heights_mm: Sequence[float] = (20, 25, 30, 35, 40),
                  posterior_fraction: float = 0.25) -> float:
    """Largest medio-lateral skin width of the heel.

    Horizontal sections at ``heights_mm`` above the ground (20–40 mm: the widest part of the heel,
    above the plantar fat pad bulge and below the malleoli) are restricted to the posterior
    ``posterior_fraction`` of the foot length; the heel width is the largest y extent found.
    """
    x_min = skin.vertices[:, 0].min()
    x_limit = x_min + posterior_fraction * foot_length_mm(skin.vertices)
    widths = []
    for z in heights_mm:
        segments = plane_section(skin, (0.0, 0.0, z), UP)
        if len(segments):
            heel = clip_segments_below(segments, axis=0, limit=x_limit).reshape(-1, 3)
            if len(heel):
                widths.append(np.ptp(heel[:, 1]))
    if not widths:
        raise ValueError("no skin in the heel region at the requested heights")
    return float(max(widths))


def malleolus_tip_heights_mm(tibia: trimesh.Trimesh, fibula: trimesh.Trimesh) -> tuple[float, float]:
    """Heights of the medial (lowest tibia point) and lateral (lowest fibula point) malleolus tips.

    The medial malleolus is the most distal part of the tibia and the lateral malleolus the most
    distal part of the fibula, so the lowest vertex of each bone is its malleolar tip.
    """
    return float(tibia.vertices[:, 2].min()), float(fibula.vertices[:, 2].min())


def vertical_tissue_thickness_mm(skin: trimesh.Trimesh, point: Sequence[float]) -> float:
    """Soft-tissue thickness straight below ``point``: distance to the first skin hit of a downward ray.

    This is the unloaded pad thickness an ultrasound probe held vertically under the bone would
    read (seed 004: heel 22.8 mm, 2nd metatarsal 13.2 mm, measured that way).
    """
    origin = np.asarray(point, float).reshape(1, 3)
    hits, _, _ = skin.ray.intersects_location(origin, -UP.reshape(1, 3), multiple_hits=True)
    below = hits[hits[:, 2] < origin[0, 2]] if len(hits) else hits
    if len(below) == 0:
        raise ValueError(f"no skin below point {origin[0].tolist()}")
    return float(origin[0, 2] - below[:, 2].max())


# --------------------------------------------------------------------------------------------
# Angles
# --------------------------------------------------------------------------------------------

def calcaneal_inclination_deg(calcaneus: trimesh.Trimesh) -> tuple[float, np.ndarray, np.ndarray]:
    """Calcaneal inclination (pitch) angle and the two points defining it.

    Radiographic definition (Steel et al. 1980): the line tangent to the plantar surface of the
    calcaneus from the most inferior point of the tuberosity to the most inferior point of the
    anterior calcaneus, against the ground. In the sagittal projection the tuberosity point is the
    lowest vertex of the posterior third of the bone; the anterior point is the vertex of the
    anterior third that makes the smallest slope from it, i.e. where the tangent line touches.

    Returns
    -------
    angle_deg, tuberosity_point, anterior_inferior_point
    """
    v = calcaneus.vertices
    x0, x1 = v[:, 0].min(), v[:, 0].max()
    third = (x1 - x0) / 3.0
    tuberosity = lowest_point(v[v[:, 0] <= x0 + third])
    anterior = v[v[:, 0] >= x1 - third]
    slopes = (anterior[:, 2] - tuberosity[2]) / (anterior[:, 0] - tuberosity[0])
    anterior_inferior = anterior[np.argmin(slopes)]
    return float(np.degrees(np.arctan(slopes.min()))), tuberosity, np.asarray(anterior_inferior, float)


def metatarsal_declination_deg(metatarsal: trimesh.Trimesh) -> float:
    """Declination of a metatarsal: its long axis (area-weighted surface PCA) against the ground."""
    return sagittal_angle_deg(surface_principal_axis(metatarsal)[1])


# --------------------------------------------------------------------------------------------
# Volume, landmarks, elements, regions, ligaments
# --------------------------------------------------------------------------------------------

def volume_and_mass(skin: trimesh.Trimesh,
                    density_g_per_cm3: tuple[float, float] = SOFT_TISSUE_DENSITY_G_PER_CM3) -> dict[str, float]:
    """Enclosed skin volume (cm³) and the mass range (kg) it implies at the given densities."""
    if not skin.is_watertight:
        raise ValueError("skin surface is not watertight; its volume is undefined")
    volume_cm3 = abs(float(skin.volume)) / 1000.0
    low, high = density_g_per_cm3
    return {"volume_cm3": volume_cm3, "mass_min_kg": volume_cm3 * low / 1000.0,
            "mass_max_kg": volume_cm3 * high / 1000.0}


def landmark_audit(landmarks: Sequence[Any], skin: trimesh.Trimesh,
                   bone_meshes: Mapping[str, trimesh.Trimesh]) -> dict[str, Any]:
    """Counts of skin/bone landmarks, name uniqueness and their distance to their structure.

    A skin landmark's distance is its unsigned distance to the skin surface. A bone landmark may lie
    on or inside its bone (joint centres are inside), so its distance is how far it lies *outside*
    the bone (0 when inside). Landmarks naming a structure that has no mesh are listed.
    """
    names = [lm.name for lm in landmarks]
    skin_lms = [lm for lm in landmarks if lm.surface.value == "skin"]
    bone_lms = [lm for lm in landmarks if lm.surface.value == "bone"]
    skin_distance = (skin.nearest.on_surface(np.array([lm.xyz for lm in skin_lms]))[1]
                     if skin_lms else np.zeros(0))
    unknown_structures = [lm.name for lm in bone_lms if lm.structure not in bone_meshes]
    placed = [lm for lm in bone_lms if lm.structure in bone_meshes]
    # signed_distance is positive inside the mesh; only the part outside counts as an error.
    bone_distance = np.array([max(0.0, -float(trimesh.proximity.signed_distance(
        bone_meshes[lm.structure], np.array([lm.xyz]))[0])) for lm in placed])
    worst_skin = skin_lms[int(np.argmax(skin_distance))].name if skin_lms else None
    worst_bone = placed[int(np.argmax(bone_distance))].name if placed else None
    return {
        "skin_landmark_count": len(skin_lms),
        "bone_landmark_count": len(bone_lms),
        "unique_landmark_names": len(set(names)) == len(names),
        "duplicate_landmark_names": sorted({n for n in names if names.count(n) > 1}),
        "skin_landmark_max_distance_mm": float(np.max(skin_distance)) if len(skin_distance) else 0.0,
        "skin_landmark_worst": worst_skin,
        "bone_landmark_max_outside_mm": float(bone_distance.max()) if placed else 0.0,
        "bone_landmark_worst": worst_bone,
        "landmarks_on_unknown_structure": unknown_structures,
    }


def bone_clearances(skin: trimesh.Trimesh, bones: Mapping[str, trimesh.Trimesh]) -> dict[str, Any]:
    """How far the bones stay from the skin and from each other.

    Issue 3 asks for closed, non-intersecting bone surfaces with joint gaps, enclosed by the skin.
    Distances are from each bone's vertices to the nearest point of the other surfaces (exact
    point-to-triangle distances), so a gap is measured between a vertex and a face, as a contact
    search in an FE solver would. Negative values are penetrations: a bone vertex outside the skin,
    or inside another bone.
    """
    names = list(bones)
    vertices = np.concatenate([bones[n].vertices for n in names])
    inside = skin.contains(vertices)
    to_skin = np.where(inside, 1.0, -1.0) * skin.nearest.on_surface(vertices)[1]  # < 0: bone pokes out
    gaps = {}
    for name in names:
        others = trimesh.util.concatenate([bones[n] for n in names if n != name])
        closest, distance, triangle = others.nearest.on_surface(bones[name].vertices)
        inside_other = others.contains(bones[name].vertices) if others.is_watertight else np.zeros(len(distance), bool)
        gaps[name] = -float(distance[inside_other].max()) if inside_other.any() else float(distance.min())
    tightest = min(gaps, key=gaps.get)
    return {"min_bone_to_skin_mm": float(to_skin.min()), "bone_vertices_outside_skin": int((~inside).sum()),
            "min_joint_gap_mm": gaps[tightest], "tightest_joint_bone": tightest}


def tissue_element_counts(tet_tissue: np.ndarray, tissue_names: Sequence[str]) -> dict[str, Any]:
    """Tetrahedra per tissue set, and how many carry no valid tissue id.

    Each tetrahedron has exactly one tissue id by construction of ``tet_tissue``; an id outside
    ``range(len(tissue_names))`` means the element belongs to no named set.
    """
    ids = np.asarray(tet_tissue)
    valid = (ids >= 0) & (ids < len(tissue_names))
    counts = np.bincount(ids[valid], minlength=len(tissue_names))
    return {"elements_per_tissue": {name: int(c) for name, c in zip(tissue_names, counts)},
            "elements_without_tissue": int((~valid).sum())}


def plantar_contact_faces(vertices: np.ndarray, faces: np.ndarray, contact_height_mm: float = 5.0,
                          min_downward_cosine: float = 0.5) -> np.ndarray:
    """Indices of skin faces forming the plantar contact area of the unloaded foot.

    A face belongs to it when it faces the ground (outward normal within 60° of −z) and its
    centroid lies within ``contact_height_mm`` of the lowest skin point. 5 mm is below the ~50 %
    compression of the thinnest plantar pad under body weight (seed 004: 6.7 mm under MTH2), so
    these faces are surely loaded in quiet standing: a conservative footprint.
    """
    triangles = vertices[faces]
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    downward = -normals[:, 2] >= min_downward_cosine * np.where(lengths > 0, lengths, np.inf)
    low = triangles.mean(axis=1)[:, 2] <= vertices[:, 2].min() + contact_height_mm
    return np.flatnonzero(downward & low)


def plantar_region_stats(vertices: np.ndarray, faces: np.ndarray,
                         regions: Mapping[str, np.ndarray], contact_height_mm: float = 5.0) -> dict[str, Any]:
    """Face count and area of each plantar region, overlaps, and coverage of the contact area."""
    area = trimesh.triangles.area(vertices[faces])
    membership = np.zeros(len(faces), dtype=int)
    per_region = {}
    for name, face_ids in regions.items():
        face_ids = np.unique(np.asarray(face_ids, dtype=np.int64))
        membership[face_ids] += 1
        per_region[name] = {"faces": int(len(face_ids)), "area_mm2": float(area[face_ids].sum())}
    contact = plantar_contact_faces(vertices, faces, contact_height_mm)
    contact_area = float(area[contact].sum())
    uncovered = contact[membership[contact] == 0]
    return {
        "regions": per_region,
        "faces_in_several_regions": int((membership > 1).sum()),
        "contact_area_mm2": contact_area,
        "contact_area_uncovered_mm2": float(area[uncovered].sum()),
        "contact_area_coverage": 1.0 - float(area[uncovered].sum()) / contact_area if contact_area else 0.0,
    }


def polyline_length_mm(points: np.ndarray) -> float:
    """Length of the path through ``points`` (origin, via points, insertion)."""
    return float(np.linalg.norm(np.diff(np.asarray(points, float), axis=0), axis=1).sum())


def ligament_length_ratios(structures: Iterable[Any]) -> dict[str, float]:
    """Ratio of the path length measured on the model to the reference length, per structure.

    Structures without a reference length (e.g. tendons not in seed 003 Table 2) are skipped.
    Several Table 2 rows share a name, so keys are the structures' own (unique) names.
    """
    return {s.name: polyline_length_mm(s.points) / s.reference_length_mm
            for s in structures if getattr(s, "reference_length_mm", None)}


# --------------------------------------------------------------------------------------------
# Targets and the assembled report
# --------------------------------------------------------------------------------------------

TARGETS: dict[str, tuple[float, float | None, str]] = {
    # figure key: (min, max or None for no upper bound, source). Ranges are those of issue 3.
    "foot_length_mm": (255.0, 270.0, "≈15 % of stature 173 cm (Fessler et al. 2005); ANSUR II male 270 mm"),
    "ball_width_mm": (95.0, 105.0, "≈38 % of foot length (Hawes & Sovak 1994)"),
    "heel_width_mm": (60.0, 70.0, "≈25 % of foot length (Hawes & Sovak 1994)"),
    "navicular_height_mm": (35.0, 50.0, "Williams & McClay 2000; Menz 1998"),
    "talus_length_mm": (55.0, 64.0, "adult male talar length 60.9 ± 2.8 mm, female 54.4 ± 2.5 mm (3D CT, "
                        "Liu et al. 2020, J Jilin Univ Med Ed 46:102): above the female mean, within 1 SD above the male"),
    "heel_pad_thickness_mm": (16.0, 23.0, "seed 004: 22.8 mm; Prichasuk 1994: 18–23 mm"),
    "mth2_pad_thickness_mm": (10.0, 15.0, "seed 004: 13.2 mm under the 2nd metatarsal head"),
    "calcaneal_inclination_deg": (15.0, 25.0, "20.3° ± 4.8° (Steel et al. 1980)"),
    "first_metatarsal_declination_deg": (18.0, 25.0, "~21° (Steel et al. 1980; Murley et al. 2009)"),
    # Issue 3 says "plausible for a ~1 kg foot": the foot segment is 1.45 % of body mass (Winter
    # 2009, Table 4.1) = 1.01 kg at 69.7 kg (seed 000 §2.1); the model also holds the leg up to the
    # cut above the malleoli (~0.3 kg more), hence the asymmetric band.
    "mass_kg": (0.8, 1.5, "foot segment 1.45 % of 69.7 kg (Winter 2009) plus the leg stump below the cut"),
    "ligament_length_ratio_min": (1 / 1.5, 1.5, "seed 003 Table 2 resting lengths, within a factor 1.5"),
    "ligament_length_ratio_max": (1 / 1.5, 1.5, "seed 003 Table 2 resting lengths, within a factor 1.5"),
    "skin_landmark_max_distance_mm": (0.0, 0.5, "issue 3: skin landmarks on the skin within 0.5 mm"),
    "bone_landmark_max_outside_mm": (0.0, 0.5, "issue 3: bone landmarks on or in their bone within 0.5 mm"),
    "skin_landmark_count": (47, 47, "seed 000 §2.3: 47 skin landmarks"),
    "bone_landmark_count": (58, 58, "seed 000 §2.3: 58 bone landmarks"),
    "contact_area_coverage": (0.99, 1.0, "issue 3: the 7 regions of seed 000 Table 3 cover the plantar contact area"),
    "n_inverted_tets": (0, 0, "issue 3: zero inverted tetrahedra"),
    "n_degenerate_tets": (0, 0, "issue 3: zero degenerate tetrahedra"),
    "elements_without_tissue": (0, 0, "issue 3: each element in exactly one tissue set"),
    "bone_vertices_outside_skin": (0, 0, "issue 3: the skin encloses all bones"),
    "min_joint_gap_mm": (0.0, None, "issue 3: non-intersecting bone surfaces with joint gaps"),
}
"""Target range and source of each checked figure."""

TETRAHEDRA_PER_LEVEL: dict[str, tuple[int, int]] = {
    "coarse": (1, 10_000), "default": (40_000, 80_000), "fine": (150_000, 200_000)}
"""Element count range of each level (issue 3; seed 000 §2.1: 183,076 elements)."""

PLANTAR_REGION_NAMES = ("first_toe", "toes_2_5", "mth_1", "mth_2_3", "mth_4_5", "midfoot", "heel")
"""The seven plantar regions of seed 000 Table 3 (DESIGN.md names)."""


def find_landmark(landmarks: Sequence[Any], *words: str, surface: str | None = None) -> Any | None:
    """The first landmark whose name contains every one of ``words`` (optionally on ``surface``)."""
    for lm in landmarks:
        if all(w in lm.name for w in words) and (surface is None or lm.surface.value == surface):
            return lm
    return None


def check_figures(figures: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """For every figure with a target in :data:`TARGETS`: value, range, source and pass flag."""
    checks = {}
    for key, (low, high, source) in TARGETS.items():
        value = figures.get(key)
        ok = value is not None and low <= value and (high is None or value <= high)
        checks[key] = {"value": value, "min": low, "max": high, "pass": bool(ok), "source": source}
    return checks


def _flag(value: bool, source: str) -> dict[str, Any]:
    """A yes/no check in the same shape as those of :func:`check_figures`."""
    return {"value": bool(value), "pass": bool(value), "source": source}


def _bone_figures(bones: Mapping[str, trimesh.Trimesh], skin: trimesh.Trimesh) -> dict[str, Any]:
    """Figures measured on the bones (and the skin below them)."""
    # The head centre is approximated by the centroid of the distal quarter of the bone.
    heads = {k: distal_part(bones[f"metatarsal_{k}"]).mean(axis=0) for k in (1, 5)}
    inclination, tuberosity, anterior = calcaneal_inclination_deg(bones["calcaneus"])
    heel_point = lowest_point(bones["calcaneus"].vertices)
    mth2_point = lowest_point(distal_part(bones["metatarsal_2"]))
    medial, lateral = malleolus_tip_heights_mm(bones["tibia"], bones["fibula"])
    return {
        "ball_width_mm": ball_width_mm(skin, heads[1], heads[5]),
        "heel_pad_thickness_mm": vertical_tissue_thickness_mm(skin, heel_point),
        "mth2_pad_thickness_mm": vertical_tissue_thickness_mm(skin, mth2_point),
        "calcaneal_inclination_deg": inclination,
        "calcaneal_inclination_points_mm": [tuberosity.tolist(), anterior.tolist()],
        "first_metatarsal_declination_deg": metatarsal_declination_deg(bones["metatarsal_1"]),
        "medial_malleolus_height_mm": medial,
        "lateral_malleolus_height_mm": lateral,
        "lateral_malleolus_lower": lateral < medial,
        **_tarsal_figures(bones),
    }


CUNEIFORMS = ("medial_cuneiform", "intermediate_cuneiform", "lateral_cuneiform")


def _tarsal_figures(bones: Mapping[str, trimesh.Trimesh]) -> dict[str, Any]:
    """Talar length and volume, cuneiform wedge widths and cuboid border lengths
    (:mod:`workers.template.bone_measures`); None for a bone the model does not have."""
    figures: dict[str, Any] = {"talus_length_mm": None, "talus_volume_cm3": None,
                               "cuboid_medial_border_mm": None, "cuboid_lateral_border_mm": None}
    if "talus" in bones:
        figures["talus_length_mm"] = talus_length_mm(bones["talus"])
        figures["talus_volume_cm3"] = abs(float(bones["talus"].volume)) / 1000.0
    for name in CUNEIFORMS:
        widths = frontal_wedge_widths_mm(bones[name]) if name in bones else (None, None)
        figures[f"{name}_plantar_width_mm"], figures[f"{name}_dorsal_width_mm"] = widths
    if "cuboid" in bones:
        figures["cuboid_medial_border_mm"], figures["cuboid_lateral_border_mm"] = cuboid_border_lengths_mm(bones["cuboid"])
    w = {k: v for k, v in figures.items() if k.endswith("_width_mm")}
    figures["cuneiforms_wedge_shaped"] = None not in w.values() and bool(
        w["medial_cuneiform_plantar_width_mm"] > w["medial_cuneiform_dorsal_width_mm"]
        and all(w[f"{n}_dorsal_width_mm"] > w[f"{n}_plantar_width_mm"] for n in CUNEIFORMS[1:]))
    figures["cuboid_medial_border_longer"] = figures["cuboid_medial_border_mm"] is not None and bool(
        figures["cuboid_medial_border_mm"] > figures["cuboid_lateral_border_mm"])
    return figures


def template_stats(model: Any) -> dict[str, Any]:
    """Every figure of issue 3 measured on ``model`` (a ``TemplateModel``), with target checks.

    Returns
    -------
    dict
        Figures keyed with their unit (``foot_length_mm``, ``calcaneal_inclination_deg``, ...), the
        landmark audit, element counts per tissue set, the tetrahedral quality summary
        (:func:`workers.template.quality.quality_summary`), plantar region statistics, ligament
        length ratios, ``checks`` (per figure: value, min, max, pass, source) and ``all_pass``.
        Everything is JSON-serialisable.
    """
    skin = model.skin_mesh()
    bones = {name: model.bone_mesh(name) for name in model.bone_faces}
    navicular = (find_landmark(model.landmarks, "navicular", "tuberosity", surface="skin")
                 or find_landmark(model.landmarks, "navicular", "tuberosity"))
    mass = volume_and_mass(skin)
    structures = [*model.ligaments, *model.fascia, *model.tendons]
    ratios = ligament_length_ratios(structures)
    quality = quality_summary(model.nodes, model.tets)
    regions = plantar_region_stats(skin.vertices, skin.faces, model.plantar_regions)
    figures: dict[str, Any] = {
        "level": model.level,
        "content_hash": model.content_hash,
        "build_seconds": dict(getattr(model, "build_seconds", {}) or {}),
        "foot_length_mm": foot_length_mm(skin.vertices),
        "heel_width_mm": heel_width_mm(skin),
        "navicular_height_mm": navicular.z_mm if navicular else None,
        "navicular_landmark": navicular.name if navicular else None,
        **_bone_figures(bones, skin),
        "volume_cm3": mass["volume_cm3"],
        "mass_kg": 0.5 * (mass["mass_min_kg"] + mass["mass_max_kg"]),
        "mass_range_kg": [mass["mass_min_kg"], mass["mass_max_kg"]],
        **landmark_audit(model.landmarks, skin, bones),
        **bone_clearances(skin, bones),
        "n_nodes": int(len(model.nodes)),
        "n_tets": int(len(model.tets)),
        "n_skin_faces": int(len(model.skin_faces)),
        **tissue_element_counts(model.tet_tissue, model.tissue_names),
        "quality": quality,
        "n_inverted_tets": quality["n_inverted"],
        "n_degenerate_tets": quality["n_degenerate"],
        "min_dihedral_deg": quality["min_dihedral_deg"],
        "plantar_regions": regions["regions"],
        "plantar_regions_missing": [n for n in PLANTAR_REGION_NAMES if regions["regions"].get(n, {}).get("faces", 0) == 0],
        "faces_in_several_regions": regions["faces_in_several_regions"],
        "contact_area_mm2": regions["contact_area_mm2"],
        "contact_area_uncovered_mm2": regions["contact_area_uncovered_mm2"],
        "contact_area_coverage": regions["contact_area_coverage"],
        "ligament_count": len(model.ligaments),
        "fascia_band_count": len(model.fascia),
        "tendon_count": len(model.tendons),
        "ligament_length_ratios": ratios,
        "ligament_length_ratio_min": min(ratios.values()) if ratios else None,
        "ligament_length_ratio_max": max(ratios.values()) if ratios else None,
    }
    checks = check_figures(figures)
    if model.level in TETRAHEDRA_PER_LEVEL:
        low, high = TETRAHEDRA_PER_LEVEL[model.level]
        checks["n_tets"] = {"value": figures["n_tets"], "min": low, "max": high,
                            "pass": low <= figures["n_tets"] <= high,
                            "source": f"issue 3: element count of the {model.level} level"}
    checks["lateral_malleolus_lower"] = _flag(figures["lateral_malleolus_lower"],
                                              "lateral tip ~1 cm below the medial (Sarrafian 2011, ch. 2)")
    checks["cuneiforms_wedge_shaped"] = _flag(figures["cuneiforms_wedge_shaped"],
                                              "frontal section: medial base plantar, intermediate and lateral base "
                                              "dorsal (Sarrafian 2011, ch. 2)")
    checks["cuboid_medial_border_longer"] = _flag(
        figures["cuboid_medial_border_longer"], "cuboid medial border ~30 mm, lateral ~20 mm (Sarrafian 2011, ch. 2)")
    checks["unique_landmark_names"] = _flag(figures["unique_landmark_names"], "issue 3: landmark names unique")
    checks["plantar_regions_non_empty"] = _flag(not figures["plantar_regions_missing"],
                                                "issue 3: the 7 regions of seed 000 Table 3, each non-empty")
    figures["checks"] = checks
    figures["all_pass"] = all(c["pass"] for c in checks.values())
    return figures
