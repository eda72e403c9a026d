"""SWE → Ogden personalisation of the plantar sets, tested on the five subjects of seed 000 Table A1."""

from __future__ import annotations

import csv
import itertools
import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from schemas.inputs import SweMeasurement, SweRegion, SweTable
from schemas.materials import MaterialMappingDocument, MaterialMappingRow
from workers.demo import write_demo_swe
from workers.ingest.swe import parse_swe
from workers.materials import (
    MEASURED_SET_OF_REGION,
    MaterialPersonalisation,
    mapping_document,
    personalise_materials,
    read_mapping_csv,
    write_mapping_csv,
)
from workers.template.materials import DEFAULT_MATERIALS, Material
from workers.template.tissues import SOFT_TISSUE_SETS

R = SweRegion
# Seed 000 Table A1 ("individual shear modulus measured by SWE method"), kPa, mean (SD) of five
# trials per region (seed 000 §2.3), subjects 1-5 in the table's column order.
TABLE_A1_KPA: dict[int, dict[SweRegion, tuple[float, float]]] = {
    1: {R.micro_chamber: (20.0, 2.2), R.macro_chamber: (11.5, 1.8), R.heel_pad: (15.9, 1.5),
        R.big_toe: (16.2, 4.7), R.first_metatarsal: (12.1, 1.43), R.fourth_metatarsal: (13.6, 2.5)},
    2: {R.micro_chamber: (18.9, 4.6), R.macro_chamber: (11.4, 2.8), R.heel_pad: (12.6, 1.2),
        R.big_toe: (11.7, 1.8), R.first_metatarsal: (8.2, 0.9), R.fourth_metatarsal: (10.1, 2.4)},
    3: {R.micro_chamber: (22.4, 4.3), R.macro_chamber: (10.8, 3.2), R.heel_pad: (15.7, 1.4),
        R.big_toe: (15.0, 1.2), R.first_metatarsal: (12.1, 1.1), R.fourth_metatarsal: (13.5, 1.1)},
    4: {R.micro_chamber: (26.7, 3.9), R.macro_chamber: (11.3, 1.2), R.heel_pad: (14.0, 1.6),
        R.big_toe: (13.5, 0.9), R.first_metatarsal: (11.7, 2.4), R.fourth_metatarsal: (16.6, 2.2)},
    5: {R.micro_chamber: (24.9, 2.4), R.macro_chamber: (12.2, 2.8), R.heel_pad: (15.5, 2.5),
        R.big_toe: (14.2, 1.9), R.first_metatarsal: (10.6, 1.2), R.fourth_metatarsal: (14.1, 2.1)},
}
SUBJECTS = sorted(TABLE_A1_KPA)
TRIALS = 5  # seed 000 §2.3: "measured in five trials"


def table_a1_swe(subject: int, drop: tuple[SweRegion, ...] = ()) -> SweTable:
    """Subject's Table A1 column in the aggregate (mean, SD, n) upload form."""
    return SweTable(measurements=[
        SweMeasurement(region=region, mean_kpa=mean, sd_kpa=sd, n=TRIALS)
        for region, (mean, sd) in TABLE_A1_KPA[subject].items() if region not in drop])


def rows_by_set(result: MaterialPersonalisation) -> dict[str, MaterialMappingRow]:
    return {row.tissue_set: row for row in result.mapping}


# --------------------------------------------------------------------- Table A1, all measured


@pytest.mark.parametrize("subject", SUBJECTS)
def test_measured_sets_take_the_mean_in_mpa_and_keep_template_alpha_nu(subject):
    result = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(subject))
    rows = rows_by_set(result)
    for region, tissue_set in MEASURED_SET_OF_REGION.items():
        mean, sd = TABLE_A1_KPA[subject][region]
        row, material, template = rows[tissue_set], result.materials[tissue_set], DEFAULT_MATERIALS[tissue_set]
        assert (row.how, row.swe_region, row.mean_kpa, row.sd_kpa, row.n) == ("measured", region.value, mean, sd, 5)
        assert row.mu_mpa == material.ogden_mu_mpa == mean / 1000.0
        assert material.model == "ogden" and material.name == tissue_set
        assert (material.ogden_alpha, material.poisson) == (template.ogden_alpha, template.poisson) == (
            row.alpha, row.poisson)
        # Near incompressibility kept: D1 = 2/K0, K0 = 2μ(1+ν)/(3(1−2ν)) with the template's ν.
        nu = template.poisson
        assert row.d1_per_mpa == pytest.approx(3 * (1 - 2 * nu) / (row.mu_mpa * (1 + nu)), rel=1e-12)
        assert row.ratio_to_template == pytest.approx(row.mu_mpa / template.ogden_mu_mpa, rel=1e-12)
    assert result.warnings == []  # Table A1 is complete and plausible


@pytest.mark.parametrize("subject", SUBJECTS)
def test_mapped_mu_follows_the_measured_ratios_within_a_subject(subject):
    rows = rows_by_set(personalise_materials(DEFAULT_MATERIALS, table_a1_swe(subject)))
    a1 = {region: mean for region, (mean, _) in TABLE_A1_KPA[subject].items()}
    micro_macro = rows["heel_pad_micro_chamber"].mu_mpa / rows["heel_pad_macro_chamber"].mu_mpa
    assert micro_macro == pytest.approx(a1[R.micro_chamber] / a1[R.macro_chamber], rel=1e-12)
    assert micro_macro > 1  # the micro chamber is the stiffer layer in every Table A1 subject
    hallux_mth1 = rows["pad_hallux"].mu_mpa / rows["pad_mth_1"].mu_mpa
    assert hallux_mth1 == pytest.approx(a1[R.big_toe] / a1[R.first_metatarsal], rel=1e-12)


def test_across_subjects_the_order_of_mu_is_the_order_of_table_a1():
    results = {s: rows_by_set(personalise_materials(DEFAULT_MATERIALS, table_a1_swe(s))) for s in SUBJECTS}
    for region, tissue_set in MEASURED_SET_OF_REGION.items():
        # Pairwise signs, so ties in Table A1 (first metatarsal 12.1 kPa in subjects 1 and 3) must
        # stay ties.
        for a, b in itertools.combinations(SUBJECTS, 2):
            swe = np.sign(TABLE_A1_KPA[a][region][0] - TABLE_A1_KPA[b][region][0])
            mu = np.sign(results[a][tissue_set].mu_mpa - results[b][tissue_set].mu_mpa)
            assert mu == swe, (region, a, b)


@pytest.mark.parametrize("subject", SUBJECTS)
def test_unmeasured_pads_and_the_unused_whole_heel_pad(subject):
    result = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(subject))
    rows = rows_by_set(result)
    a1 = TABLE_A1_KPA[subject]
    mth_2_3 = rows["pad_mth_2_3"]
    assert mth_2_3.how == "nearest:first_metatarsal+fourth_metatarsal"
    assert mth_2_3.swe_regions == [R.first_metatarsal, R.fourth_metatarsal]
    assert mth_2_3.mu_mpa == pytest.approx((a1[R.first_metatarsal][0] + a1[R.fourth_metatarsal][0]) / 2000)
    assert (mth_2_3.sd_kpa, mth_2_3.n) == (None, None)
    lesser = rows["pad_lesser_toes"]
    assert (lesser.how, lesser.mu_mpa, lesser.sd_kpa) == ("nearest:big_toe", a1[R.big_toe][0] / 1000, a1[R.big_toe][1])
    for tissue_set in ("fat_muscle", "cartilage"):
        assert rows[tissue_set].how == "table_1_default"
        assert result.materials[tissue_set] is DEFAULT_MATERIALS[tissue_set]
    # Both chambers measured: the whole-heel value is recorded but sets nothing.
    document = mapping_document(result)
    heel = next(r for r in document["regions"] if r["region"] == "heel_pad")
    assert heel["measured"] and heel["mean_kpa"] == a1[R.heel_pad][0] and heel["used_by"] == []
    assert not any(row.swe_region and "heel_pad" in row.swe_region for row in result.mapping)


def test_result_covers_the_template_table_and_is_deterministic():
    first = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(2))
    assert list(first.materials) == list(DEFAULT_MATERIALS)
    assert [row.tissue_set for row in first.mapping] == list(SOFT_TISSUE_SETS)
    untouched = set(DEFAULT_MATERIALS) - set(SOFT_TISSUE_SETS)  # bones, skin, cortical shell
    assert all(first.materials[k] is DEFAULT_MATERIALS[k] for k in untouched)
    assert personalise_materials(DEFAULT_MATERIALS, table_a1_swe(2)) == first
    assert mapping_document(first) == mapping_document(personalise_materials(DEFAULT_MATERIALS, table_a1_swe(2)))


# ------------------------------------------------------------------------------- fallbacks


def test_missing_chamber_takes_the_whole_heel_pad_then_the_table_1_default():
    a1 = TABLE_A1_KPA[1]
    result = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(1, drop=(R.micro_chamber,)))
    micro = rows_by_set(result)["heel_pad_micro_chamber"]
    assert (micro.how, micro.swe_region, micro.mu_mpa) == ("nearest:heel_pad", "heel_pad", a1[R.heel_pad][0] / 1000)
    assert rows_by_set(result)["heel_pad_macro_chamber"].how == "measured"
    assert any("no SWE for micro_chamber: heel_pad_micro_chamber is nearest:heel_pad" in w for w in result.warnings)
    assert any("stands in for heel_pad_micro_chamber" in w for w in result.warnings)

    neither = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(1, drop=(R.micro_chamber, R.heel_pad)))
    micro = rows_by_set(neither)["heel_pad_micro_chamber"]
    assert (micro.how, micro.swe_region, micro.mean_kpa) == ("table_1_default", None, None)
    assert neither.materials["heel_pad_micro_chamber"] is DEFAULT_MATERIALS["heel_pad_micro_chamber"]
    assert micro.mu_mpa == DEFAULT_MATERIALS["heel_pad_micro_chamber"].ogden_mu_mpa and micro.ratio_to_template == 1
    # The forefoot never stands in for the heel.
    assert all(row.swe_region != "big_toe" for row in neither.mapping if row.tissue_set.startswith("heel"))


@pytest.mark.parametrize(("drop", "expected"), [
    ((R.big_toe,), {"pad_hallux": "nearest:first_metatarsal", "pad_lesser_toes": "nearest:fourth_metatarsal"}),
    ((R.first_metatarsal,), {"pad_mth_1": "nearest:fourth_metatarsal", "pad_mth_2_3": "nearest:fourth_metatarsal",
                             "pad_mth_4_5": "measured"}),
    ((R.fourth_metatarsal,), {"pad_mth_4_5": "nearest:first_metatarsal", "pad_mth_2_3": "nearest:first_metatarsal"}),
    ((R.first_metatarsal, R.fourth_metatarsal), {"pad_mth_1": "nearest:big_toe", "pad_mth_2_3": "nearest:big_toe",
                                                 "pad_mth_4_5": "nearest:big_toe", "pad_hallux": "measured"}),
])
def test_missing_forefoot_region_takes_its_nearest_measured_region(drop, expected):
    result = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(4, drop=drop))
    rows = rows_by_set(result)
    for tissue_set, how in expected.items():
        assert rows[tissue_set].how == how
        if how.startswith("nearest:"):
            source = R(how.removeprefix("nearest:"))
            assert rows[tissue_set].mu_mpa == TABLE_A1_KPA[4][source][0] / 1000
    for region in drop:
        assert any(w.startswith(f"no SWE for {region.value}:") for w in result.warnings)


def test_no_forefoot_measurement_keeps_the_template_pads():
    forefoot = (R.big_toe, R.first_metatarsal, R.fourth_metatarsal)
    result = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(3, drop=forefoot))
    for tissue_set in ("pad_hallux", "pad_lesser_toes", "pad_mth_1", "pad_mth_2_3", "pad_mth_4_5"):
        row = rows_by_set(result)[tissue_set]
        assert result.materials[tissue_set] is DEFAULT_MATERIALS[tissue_set]
        # The template's pads are the Table A1 cohort means, and the row says which site's.
        assert (row.how, row.ratio_to_template) == ("table_a1_cohort_mean", 1.0)
        assert row.mean_kpa == pytest.approx(row.mu_mpa * 1000)
        assert "Table A1 cohort mean" in row.note
    assert rows_by_set(result)["pad_mth_2_3"].swe_region == "first_metatarsal+fourth_metatarsal"
    assert rows_by_set(result)["heel_pad_micro_chamber"].how == "measured"


def test_no_swe_gives_the_template_with_every_row_a_default():
    result = personalise_materials(DEFAULT_MATERIALS, None)
    assert result.materials == DEFAULT_MATERIALS and result.materials is not DEFAULT_MATERIALS
    pads = {"pad_hallux", "pad_lesser_toes", "pad_mth_1", "pad_mth_2_3", "pad_mth_4_5"}
    assert [row.how for row in result.mapping] == [
        "table_a1_cohort_mean" if s in pads else "table_1_default" for s in SOFT_TISSUE_SETS]
    assert all(row.ratio_to_template == 1.0 for row in result.mapping)
    assert all((row.mean_kpa is None) == (row.tissue_set not in pads) for row in result.mapping)
    assert len(result.warnings) == 1 and "no SWE table" in result.warnings[0]
    document = mapping_document(result)
    assert document["swe_provided"] is False and not any(r["measured"] for r in document["regions"])


# ---------------------------------------------------------------------- values and warnings


def test_values_outside_2_to_200_kpa_are_used_and_warned_about():
    # Subject 1 with the macro chamber typed in Pa and a big-toe trial typed in MPa-ish units.
    table = SweTable(measurements=[
        SweMeasurement(region=R.micro_chamber, mean_kpa=20.0, sd_kpa=2.2, n=5),
        SweMeasurement(region=R.macro_chamber, mean_kpa=11500.0, sd_kpa=1800.0, n=5),
        SweMeasurement(region=R.big_toe, shear_modulus_kpa=[16.0, 0.5, 17.0]),
    ])
    result = personalise_materials(DEFAULT_MATERIALS, table)
    range_warnings = [w for w in result.warnings if "outside the plausible 2-200 kPa" in w]
    assert len(range_warnings) == 2
    assert range_warnings[0].startswith("macro_chamber: 11500 kPa") and "heel_pad_macro_chamber" in range_warnings[0]
    assert range_warnings[1].startswith("big_toe: 0.5 kPa") and "pad_hallux, pad_lesser_toes" in range_warnings[1]
    assert rows_by_set(result)["heel_pad_macro_chamber"].mu_mpa == 11.5  # warned, not dropped
    assert any("not stiffer than macro_chamber" in w for w in result.warnings)


def test_swapped_chamber_labels_are_flagged():
    a1 = TABLE_A1_KPA[5]
    swapped = SweTable(measurements=[
        SweMeasurement(region=R.micro_chamber, mean_kpa=a1[R.macro_chamber][0], sd_kpa=1.0),
        SweMeasurement(region=R.macro_chamber, mean_kpa=a1[R.micro_chamber][0], sd_kpa=1.0),
    ])
    result = personalise_materials(DEFAULT_MATERIALS, swapped)
    assert any("unlike all five subjects of seed 000 Table A1" in w for w in result.warnings)


@pytest.mark.parametrize("trials", [[12.0, -3.1], [12.0, 0.0], [12.0, "abc"], [12.0, math.nan], [math.inf]])
def test_non_positive_or_non_numeric_trials_never_reach_the_mapping(trials):
    with pytest.raises(ValidationError):
        SweMeasurement(region=R.heel_pad, shear_modulus_kpa=trials)


@pytest.mark.parametrize("mean", [0.0, -15.9, "n/a"])
def test_non_positive_or_non_numeric_means_are_refused(mean):
    with pytest.raises(ValidationError):
        SweMeasurement(region=R.heel_pad, mean_kpa=mean, sd_kpa=1.5)


def test_raw_trials_aggregate_to_numpy_mean_and_sample_sd():
    rng = np.random.default_rng(7)
    trials = {region: rng.uniform(low, high, TRIALS) for region, (low, high) in
              {R.micro_chamber: (15, 30), R.macro_chamber: (8, 15), R.big_toe: (10, 20),
               R.first_metatarsal: (7, 14), R.fourth_metatarsal: (9, 18)}.items()}
    table = SweTable(measurements=[SweMeasurement(region=r, shear_modulus_kpa=v.tolist()) for r, v in trials.items()])
    rows = rows_by_set(personalise_materials(DEFAULT_MATERIALS, table))
    for region, values in trials.items():
        row = rows[MEASURED_SET_OF_REGION[region]]
        assert row.n == TRIALS
        assert row.mean_kpa == pytest.approx(np.mean(values), rel=1e-12)
        assert row.sd_kpa == pytest.approx(np.std(values, ddof=1), rel=1e-12)
        assert row.mu_mpa == pytest.approx(np.mean(values) / 1000, rel=1e-12)


def test_demo_trial_csv_reproduces_table_a1_subject_1(tmp_path):
    # workers.demo draws five trials per region whose sample mean and SD are Table A1 subject 1's.
    swe = parse_swe(write_demo_swe(tmp_path / "swe.csv"), "csv")
    rows = rows_by_set(personalise_materials(DEFAULT_MATERIALS, swe))
    for region, tissue_set in MEASURED_SET_OF_REGION.items():
        mean, sd = TABLE_A1_KPA[1][region]
        assert rows[tissue_set].n == TRIALS
        assert rows[tissue_set].mean_kpa == pytest.approx(mean, rel=1e-9)
        assert rows[tissue_set].sd_kpa == pytest.approx(sd, rel=1e-9)


def test_non_ogden_template_set_is_personalised_as_ogden_with_a_warning():
    elastic = Material(name="pad_elastic", model="elastic", density_g_per_mm3=0.001,
                       youngs_modulus_mpa=0.03, poisson=0.49, source="a user's template")
    template = {**DEFAULT_MATERIALS, "pad_mth_1": elastic}
    result = personalise_materials(template, table_a1_swe(1))
    material = result.materials["pad_mth_1"]
    assert (material.model, material.ogden_alpha, material.poisson) == ("ogden", 6.82, 0.49)
    assert rows_by_set(result)["pad_mth_1"].template_mu_mpa == pytest.approx(0.03 / (2 * 1.49))
    assert any(w.startswith("pad_mth_1: template material 'pad_elastic' is elastic") for w in result.warnings)


def test_measured_region_without_a_set_in_the_template_is_reported():
    template = {k: v for k, v in DEFAULT_MATERIALS.items() if k not in ("pad_hallux", "pad_lesser_toes")}
    swe = SweTable(measurements=[SweMeasurement(region=R.big_toe, mean_kpa=16.2, sd_kpa=4.7, n=5)])
    result = personalise_materials(template, swe)
    assert "pad_hallux" not in rows_by_set(result) and set(result.materials) == set(template)
    # The metatarsal pads still fall back on the big toe; the warning is about the toe sets.
    assert rows_by_set(result)["pad_mth_1"].how == "nearest:big_toe"
    document = mapping_document(result)
    toe = next(r for r in document["regions"] if r["region"] == "big_toe")
    assert toe["used_by"] == ["pad_mth_1", "pad_mth_2_3", "pad_mth_4_5"]
    assert not any("big_toe measured but" in w for w in result.warnings)

    no_pads = {k: v for k, v in DEFAULT_MATERIALS.items() if not k.startswith("pad_")}
    result = personalise_materials(no_pads, swe)
    assert any(w.startswith("big_toe measured but the template has none of the sets it maps to")
               for w in result.warnings)
    assert result.materials == no_pads


# ------------------------------------------------------------------------ files and documents


def test_mapping_csv_round_trip(tmp_path):
    result = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(3, drop=(R.big_toe,)))
    path = write_mapping_csv(result, tmp_path / "swe_mapping.csv")
    assert read_mapping_csv(path) == result.mapping
    with path.open(newline="") as handle:
        records = list(csv.DictReader(handle))
    assert [r["tissue_set"] for r in records] == list(SOFT_TISSUE_SETS)
    assert list(records[0])[:11] == ["tissue_set", "swe_region", "how", "mean_kpa", "sd_kpa", "n", "mu_mpa",
                                     "alpha", "d1_per_mpa", "template_mu_mpa", "ratio_to_template"]
    fat = records[0]
    assert (fat["how"], fat["swe_region"], fat["mean_kpa"]) == ("table_1_default", "", "")
    hallux = next(r for r in records if r["tissue_set"] == "pad_hallux")
    assert (hallux["how"], float(hallux["mu_mpa"])) == ("nearest:first_metatarsal", 0.0121)


def test_mapping_document_is_json_and_validates():
    result = personalise_materials(DEFAULT_MATERIALS, table_a1_swe(2))
    document = json.loads(json.dumps(mapping_document(result)))
    parsed = MaterialMappingDocument.model_validate(document)
    assert parsed.rows == result.mapping and parsed.swe_provided
    assert [r.region for r in parsed.regions] == list(SweRegion)
    micro = next(r for r in parsed.regions if r.region == R.micro_chamber)
    assert (micro.mean_kpa, micro.sd_kpa, micro.n, micro.used_by) == (18.9, 4.6, 5, ["heel_pad_micro_chamber"])
    assert any("Erdemir" in rule for rule in parsed.rules)


def test_row_schema_refuses_an_inconsistent_row():
    good = rows_by_set(personalise_materials(DEFAULT_MATERIALS, table_a1_swe(1)))["pad_mth_1"]
    fields = good.model_dump()
    with pytest.raises(ValidationError):
        MaterialMappingRow(**{**fields, "how": "measured", "swe_region": None})
    with pytest.raises(ValidationError):
        MaterialMappingRow(**{**fields, "how": "nearest:big_toe"})  # names another region
    with pytest.raises(ValidationError):
        MaterialMappingRow(**{**fields, "how": "table_1_default"})  # a default with a measurement
    with pytest.raises(ValidationError):
        MaterialMappingRow(**{**fields, "swe_region": "forefoot", "how": "nearest:forefoot"})
