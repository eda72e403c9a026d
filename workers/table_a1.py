"""Seed 000 Table A1: the five volunteers' height, weight and SWE shear moduli, as published.

"Subject information and individual shear modulus measured by SWE method": per subject the
height (cm), weight (kg), BMI, and per plantar site the mean (SD) shear modulus in kPa of five
trials (seed 000 §2.3). One copy of the table serves the demo subject (subject 1,
:mod:`workers.demo`), the demo cohort (:mod:`workers.study.demo_cohort`) and the template's
forefoot-pad default (:mod:`workers.template.materials`), so no figure is typed twice.

Sites are named as :class:`schemas.inputs.SweRegion` values; this module is plain data and
imports nothing of the project, so the template can use it.
"""

from __future__ import annotations

import statistics

TABLE_A1_SOURCE = "seed 000 Table A1 (Subject information and individual shear modulus measured by SWE method)"
TRIALS_PER_SITE = 5  # seed 000 §2.3: "measured in five trials"

#: Seed 000 Table A1: height (cm), weight (kg), BMI, shear modulus mean (SD) in kPa per SWE site.
TABLE_A1: tuple[dict, ...] = (
    {"subject": "subject1", "height_cm": 175.0, "mass_kg": 58.0, "bmi": 18.9,
     "swe_kpa": {"micro_chamber": (20.0, 2.2), "macro_chamber": (11.5, 1.8), "heel_pad": (15.9, 1.5),
                 "big_toe": (16.2, 4.7), "first_metatarsal": (12.1, 1.43), "fourth_metatarsal": (13.6, 2.5)}},
    {"subject": "subject2", "height_cm": 167.0, "mass_kg": 52.0, "bmi": 18.6,
     "swe_kpa": {"micro_chamber": (18.9, 4.6), "macro_chamber": (11.4, 2.8), "heel_pad": (12.6, 1.2),
                 "big_toe": (11.7, 1.8), "first_metatarsal": (8.2, 0.9), "fourth_metatarsal": (10.1, 2.4)}},
    {"subject": "subject3", "height_cm": 177.0, "mass_kg": 70.0, "bmi": 22.3,
     "swe_kpa": {"micro_chamber": (22.4, 4.3), "macro_chamber": (10.8, 3.2), "heel_pad": (15.7, 1.4),
                 "big_toe": (15.0, 1.2), "first_metatarsal": (12.1, 1.1), "fourth_metatarsal": (13.5, 1.1)}},
    {"subject": "subject4", "height_cm": 170.0, "mass_kg": 57.0, "bmi": 19.7,
     "swe_kpa": {"micro_chamber": (26.7, 3.9), "macro_chamber": (11.3, 1.2), "heel_pad": (14.0, 1.6),
                 "big_toe": (13.5, 0.9), "first_metatarsal": (11.7, 2.4), "fourth_metatarsal": (16.6, 2.2)}},
    {"subject": "subject5", "height_cm": 173.0, "mass_kg": 65.0, "bmi": 21.7,
     "swe_kpa": {"micro_chamber": (24.9, 2.4), "macro_chamber": (12.2, 2.8), "heel_pad": (15.5, 2.5),
                 "big_toe": (14.2, 1.9), "first_metatarsal": (10.6, 1.2), "fourth_metatarsal": (14.1, 2.1)}},
)


def cohort_mean_kpa(site: str) -> float:
    """Mean over the five subjects of a site's mean shear modulus (kPa), e.g. 14.12 for ``big_toe``."""
    try:
        return statistics.fmean(entry["swe_kpa"][site][0] for entry in TABLE_A1)
    except KeyError:
        raise KeyError(f"seed 000 Table A1 has no SWE site {site!r}") from None
