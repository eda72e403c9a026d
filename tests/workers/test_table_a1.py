"""Seed 000 Table A1 as data: one copy, self-consistent, and what the demo subject takes from it."""

from __future__ import annotations

import pytest

from schemas.inputs import SweRegion
from workers import demo
from workers.table_a1 import TABLE_A1, cohort_mean_kpa


def test_table_a1_is_self_consistent():
    """Seed 000 Table A1 prints BMI beside height and weight; the three agree to its rounding."""
    assert [s["height_cm"] for s in TABLE_A1] == [175, 167, 177, 170, 173]
    assert [s["mass_kg"] for s in TABLE_A1] == [58, 52, 70, 57, 65]
    for entry in TABLE_A1:
        assert entry["mass_kg"] / (entry["height_cm"] / 100) ** 2 == pytest.approx(entry["bmi"], abs=0.06)
        assert set(entry["swe_kpa"]) == {region.value for region in SweRegion}
    # The paper: "five healthy volunteers (172 cm and 60.4 kg on average)" (seed 000 §2.3).
    assert sum(s["height_cm"] for s in TABLE_A1) / 5 == pytest.approx(172.4)
    assert sum(s["mass_kg"] for s in TABLE_A1) / 5 == pytest.approx(60.4)
    assert TABLE_A1[1]["swe_kpa"]["first_metatarsal"] == (8.2, 0.9)


def test_cohort_means_are_the_column_means_of_table_a1():
    # Hand sums of the printed columns: big toe 16.2 + 11.7 + 15.0 + 13.5 + 14.2 = 70.6, ...
    assert cohort_mean_kpa("big_toe") == pytest.approx(70.6 / 5)
    assert cohort_mean_kpa("first_metatarsal") == pytest.approx(54.7 / 5)
    assert cohort_mean_kpa("fourth_metatarsal") == pytest.approx(67.9 / 5)
    with pytest.raises(KeyError, match="no SWE site 'ankle'"):
        cohort_mean_kpa("ankle")


def test_the_demo_subject_is_subject_1():
    assert (demo.SUBJECT_1_HEIGHT_CM, demo.SUBJECT_1_MASS_KG) == (175.0, 58.0)
    assert demo.SUBJECT_1_SWE_KPA[SweRegion.big_toe] == (16.2, 4.7)
    assert demo.SUBJECT_1_SWE_KPA[SweRegion.micro_chamber] == (20.0, 2.2)
