"""The demo cohort: a short offline run of seed 000 Table A1's volunteers on the coarse template."""

from __future__ import annotations

import pytest

from workers.materials import personalise_materials
from workers.study.demo_cohort import MISSING_NOTES, SYNTHETIC_NOTE, TABLE_A1, foot_scale, run_demo_cohort, swe_table


def test_swe_table_personalises_the_plantar_sets(coarse_template):
    result = personalise_materials(coarse_template.materials, swe_table(TABLE_A1[0]))
    micro = next(row for row in result.mapping if row.tissue_set == "heel_pad_micro_chamber")
    assert micro.mu_mpa == pytest.approx(0.020)  # Table A1 subject 1: micro-chamber 20 (2.2) kPa
    assert foot_scale(175.0) == pytest.approx(0.15 * 1750 / 262.0, rel=0.01)


def test_demo_run_is_real_and_says_what_is_missing(tmp_path, coarse_template, template_cache_dir):
    document = run_demo_cohort(tmp_path, level="coarse", cache_dir=template_cache_dir, subjects=2, n_frames=21,
                               gait_files=False)
    assert document["synthetic_geometry"] is True
    assert document["notes"] == [SYNTHETIC_NOTE, *MISSING_NOTES]
    assert set(document["cohort"]) == {"subject1", "subject2"}
    subject = document["cohort"]["subject1"]
    # Bone landmarks follow the synthetic map exactly with the MRI control points, not with skin only.
    assert subject["bone_landmark_rms_error_mm"]["mri"] < 1e-6 < subject["bone_landmark_rms_error_mm"]["optical"]
    assert subject["mri"]["frames_converged"] == subject["mri"]["frames"] == 21
    tests = document["pressure"]["mann_whitney"]
    assert tests["mri_vs_optical"]["available"] and tests["mri_vs_optical"]["n1"] == 2 * 4 * 7
    assert not tests["mri_vs_experiment"]["available"] and not tests["optical_vs_experiment"]["available"]
    assert document["strain"]["mann_whitney_mri_vs_optical"]["available"]
    assert "results/study.json" in document["files"] and "plots/study_pressure_fig5.png" in document["files"]
    assert (tmp_path / "subjects" / "subject2" / "gait" / "mri" / "results" / "gait_metrics.json").is_file()
