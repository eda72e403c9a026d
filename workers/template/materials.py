"""Default material table of the template: seed 000 Table 1, keyed by tissue set.

Every figure below is read from seed 000 Table 1 (``000_3651e48235088018.txt``) unless said
otherwise; densities are given in g/mm³ as the table states them, and converted to t/mm³ (the
mass unit of the N–mm–s system the solvers use) by :attr:`Material.density_t_per_mm3`.

Two things the table does not give:

* **Ogden α.** Table 1 gives one stiffness per Ogden tissue (in its "Young modulus" column) and
  cites Erdemir et al. 2006 (J Biomech 39:1279–1286, inverse FE of heel-pad indentation, first-
  order Ogden fits of 20 subjects) for the heel pad; we take α = 6.82, the mean of that study,
  for the heel-pad chambers and the filled muscle (the same law, seed 000 §2.1).
  The first-order Ogden μ is the initial shear modulus, μ = E / (2(1 + ν)); for the chambers that
  gives 20.4 kPa (micro) and 10.1 kPa (macro), close to the SWE shear moduli of seed 000
  Table A1 (micro 18.9–26.7 kPa, macro 10.8–12.2 kPa); that is how the range "0.0612–0.0303 MPa"
  is split between the micro (stiffer) and the macro chamber.
* **Mooney–Rivlin constants of cartilage.** Only E = 45 MPa, ν = 0.4 are given; we keep the
  initial shear modulus G = E / (2(1 + ν)) = 2(C10 + C01) and set C01 = 0 (the neo-Hookean limit),
  stated in the record's ``source``.

* **Forefoot pads.** Table 1 has no entry for the plantar pads under the metatarsal heads and
  the toes; read literally they would be "filled muscle" (E = 9.52 kPa, μ = 3.2 kPa). Seed 000's
  own SWE measurements (Table A1) put that tissue at μ = 8.2–16.6 kPa, 3–5 times stiffer, and
  at μ = 3.2 kPa (bulk modulus 0.32 MPa, of the order of the plantar pressure) the pads of the
  FE stance lost up to 91 % of their volume (J = 0.09) and heel rise and pre-swing diverged
  (``docs/fe_model.md``). So each pad takes the **Table A1 cohort mean** of the SWE site that
  personalises it (:data:`COHORT_PAD_SITES`, the first choice of ``workers.materials``'
  ``SWE_SOURCES``): hallux and lesser toes 14.1 kPa (big toe), MTH 1 10.9 kPa (first
  metatarsal), MTH 2–3 12.3 kPa (mean of first and fourth), MTH 4–5 13.6 kPa (fourth); ν,
  α and density stay those of filled muscle. A subject's SWE upload replaces them as before.

The plastic part of the "elastic-plastic" bone law (Cowper–Symonds, seed 000 §2.1, C = 360.5,
P = 3.6) has no yield stress in the table; only the strain-rate coefficients are recorded.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from typing import Literal

from workers.table_a1 import TABLE_A1_SOURCE, cohort_mean_kpa
from workers.template.dimensions import BONE_NAMES
from workers.template.tissues import BONE_SET_PREFIX, SKIN_SET, SOFT_TISSUE_SETS

MaterialModel = Literal["elastic", "ogden", "mooney_rivlin", "elastic_plastic"]

_TABLE_1 = "seed 000 Table 1"
#: First-order Ogden exponent, mean of the 20 heel pads of Erdemir et al. 2006 (see module doc).
OGDEN_ALPHA_HEEL_PAD = 6.82
#: Cowper–Symonds strain-rate coefficients of the bone law (seed 000 §2.1).
COWPER_SYMONDS_C_PER_S = 360.5
COWPER_SYMONDS_P = 3.6


@dataclass(frozen=True)
class Material:
    """One constitutive record.

    Attributes
    ----------
    name : str
    model : {"elastic", "ogden", "mooney_rivlin", "elastic_plastic"}
    density_g_per_mm3 : float
        As seed 000 Table 1 states it.
    youngs_modulus_mpa : float
        Small-strain Young's modulus (for Ogden tissues: the table's stiffness, E = 2μ(1 + ν)).
    poisson : float
    ogden_mu_mpa, ogden_alpha, ogden_d1_per_mpa : float or None
        First-order Ogden constants (Abaqus/CalculiX convention: μ initial shear modulus,
        D1 = 2 / K0 with K0 the initial bulk modulus).
    mooney_c10_mpa, mooney_c01_mpa : float or None
        Mooney–Rivlin constants.
    thickness_mm : float or None
        Shell thickness (skin, cortical bone); ``None`` for solids.
    shell_material : str or None
        Name of the shell material that covers this solid (cortical bone over trabecular bone).
    source : str
        Where the figures come from.
    """

    name: str
    model: MaterialModel
    density_g_per_mm3: float
    youngs_modulus_mpa: float
    poisson: float
    source: str
    ogden_mu_mpa: float | None = None
    ogden_alpha: float | None = None
    ogden_d1_per_mpa: float | None = None
    mooney_c10_mpa: float | None = None
    mooney_c01_mpa: float | None = None
    thickness_mm: float | None = None
    shell_material: str | None = None

    @property
    def density_t_per_mm3(self) -> float:
        """Density in tonne/mm³ (1 g = 1e-6 t), the consistent unit for N, mm, s."""
        return self.density_g_per_mm3 * 1e-6

    @property
    def shear_modulus_mpa(self) -> float:
        """Initial shear modulus G = E / (2(1 + ν))."""
        return self.youngs_modulus_mpa / (2.0 * (1.0 + self.poisson))

    @property
    def bulk_modulus_mpa(self) -> float:
        """Initial bulk modulus K = E / (3(1 − 2ν))."""
        return self.youngs_modulus_mpa / (3.0 * (1.0 - 2.0 * self.poisson))

    def as_dict(self) -> dict:
        out = asdict(self)
        out["density_t_per_mm3"] = self.density_t_per_mm3
        return out


def ogden_from_table(name: str, density_g_per_mm3: float, youngs_modulus_mpa: float,
                     poisson: float, source: str,
                     alpha: float = OGDEN_ALPHA_HEEL_PAD) -> Material:
    """First-order Ogden record from a Table 1 stiffness E and ν (μ = G, D1 = 2/K)."""
    shear = youngs_modulus_mpa / (2.0 * (1.0 + poisson))
    bulk = youngs_modulus_mpa / (3.0 * (1.0 - 2.0 * poisson))
    return Material(name=name, model="ogden", density_g_per_mm3=density_g_per_mm3,
                    youngs_modulus_mpa=youngs_modulus_mpa, poisson=poisson,
                    ogden_mu_mpa=shear, ogden_alpha=alpha, ogden_d1_per_mpa=2.0 / bulk,
                    source=source)


def ogden_from_shear(name: str, density_g_per_mm3: float, shear_modulus_mpa: float, poisson: float,
                     source: str, alpha: float = OGDEN_ALPHA_HEEL_PAD) -> Material:
    """First-order Ogden record whose μ is exactly ``shear_modulus_mpa`` (e.g. an SWE mean)."""
    record = ogden_from_table(name, density_g_per_mm3, 2.0 * shear_modulus_mpa * (1.0 + poisson),
                              poisson, source, alpha=alpha)
    # ogden_from_table divides E by 2(1 + ν) again: put μ back so the record carries it unrounded.
    return replace(record, ogden_mu_mpa=shear_modulus_mpa)


def _cartilage() -> Material:
    youngs, poisson = 45.0, 0.4
    shear = youngs / (2.0 * (1.0 + poisson))
    return Material(name="cartilage", model="mooney_rivlin", density_g_per_mm3=0.0018,
                    youngs_modulus_mpa=youngs, poisson=poisson, mooney_c10_mpa=shear / 2.0,
                    mooney_c01_mpa=0.0,
                    source=f"{_TABLE_1} (Dakin et al. 2001); C01 = 0 assumed, G = 2 C10")


_BONE_LAW = (f"Cowper-Symonds C = {COWPER_SYMONDS_C_PER_S} /s, P = {COWPER_SYMONDS_P} "
             "(seed 000 §2.1); yield stress not given")

CORTICAL_BONE = Material(
    name="cortical_bone", model="elastic_plastic", density_g_per_mm3=0.0019,
    youngs_modulus_mpa=16000.0, poisson=0.3, thickness_mm=1.5,
    source=f"{_TABLE_1} (Schuster et al. 2000): midpoints of 0.0018-0.002 g/mm3 and "
           f"12000-20000 MPa; shell 1.5 mm; {_BONE_LAW}")
TRABECULAR_BONE = Material(
    name="trabecular_bone", model="elastic_plastic", density_g_per_mm3=0.0016,
    youngs_modulus_mpa=7200.0, poisson=0.3, shell_material=CORTICAL_BONE.name,
    source=f"{_TABLE_1} (Nakamura et al. 1981); {_BONE_LAW}")
TIBIA_FIBULA = Material(
    name="tibia_fibula", model="elastic_plastic", density_g_per_mm3=0.0016,
    youngs_modulus_mpa=1200.0, poisson=0.3,
    source=f"{_TABLE_1} (Mo et al. 2012); {_BONE_LAW}")
SKIN = Material(
    name="skin", model="elastic", density_g_per_mm3=9.2e-4, youngs_modulus_mpa=1.17e-3,
    poisson=0.4, thickness_mm=1.2, source=f"{_TABLE_1} (Al-Dirini et al. 2016), 2D shell")
FILLED_MUSCLE = ogden_from_table(
    "filled_muscle", 0.00112, 0.00952, 0.495,
    f"{_TABLE_1} (Mo et al. 2019, 2020), Ogden-QLV (viscous part not modelled); "
    "alpha from Erdemir et al. 2006")
MICRO_CHAMBER = ogden_from_table(
    "heel_pad_micro_chamber", 0.001, 0.0612, 0.499,
    f"{_TABLE_1} upper value of 0.0612-0.0303 MPa (Mo et al. 2019); alpha from "
    "Erdemir et al. 2006")
MACRO_CHAMBER = ogden_from_table(
    "heel_pad_macro_chamber", 0.001, 0.0303, 0.499,
    f"{_TABLE_1} lower value of 0.0612-0.0303 MPa (Mo et al. 2019); alpha from "
    "Erdemir et al. 2006")
CARTILAGE = _cartilage()

#: Forefoot pad set → the seed 000 Table A1 SWE site(s) whose cohort mean sets its default μ
#: (two sites: the mean of both). The same sites personalise the pads first (workers.materials).
COHORT_PAD_SITES: dict[str, tuple[str, ...]] = {
    "pad_hallux": ("big_toe",),
    "pad_lesser_toes": ("big_toe",),
    "pad_mth_1": ("first_metatarsal",),
    "pad_mth_2_3": ("first_metatarsal", "fourth_metatarsal"),
    "pad_mth_4_5": ("fourth_metatarsal",),
}
COHORT_PAD_MATERIAL = "forefoot_pad_table_a1_cohort_mean"


def cohort_pad_shear_kpa(tissue_set: str) -> float:
    """Default μ (kPa) of a forefoot pad: the mean over its sites of the Table A1 cohort means."""
    sites = COHORT_PAD_SITES[tissue_set]
    return sum(cohort_mean_kpa(site) for site in sites) / len(sites)


def _cohort_pad(tissue_set: str) -> Material:
    sites = " and ".join(COHORT_PAD_SITES[tissue_set])
    return ogden_from_shear(
        COHORT_PAD_MATERIAL, FILLED_MUSCLE.density_g_per_mm3, cohort_pad_shear_kpa(tissue_set) / 1000.0,
        FILLED_MUSCLE.poisson,
        f"{TABLE_A1_SOURCE}: mu = mean over the five subjects of {sites}; nu, alpha and density of "
        f"filled muscle ({_TABLE_1} has no forefoot-pad entry; module docstring)")

_SOFT_TISSUE_MATERIAL = {
    "fat_muscle": FILLED_MUSCLE,
    "heel_pad_micro_chamber": MICRO_CHAMBER,
    "heel_pad_macro_chamber": MACRO_CHAMBER,
    "cartilage": CARTILAGE,
}


def _default_materials() -> dict[str, Material]:
    table: dict[str, Material] = {SKIN_SET: SKIN, "cortical_bone": CORTICAL_BONE}
    for tissue in SOFT_TISSUE_SETS:
        if tissue in COHORT_PAD_SITES:
            table[tissue] = _cohort_pad(tissue)
        else:
            table[tissue] = _SOFT_TISSUE_MATERIAL.get(tissue, FILLED_MUSCLE)
    for bone in BONE_NAMES:
        leg = bone in ("tibia", "fibula")
        table[f"{BONE_SET_PREFIX}{bone}"] = TIBIA_FIBULA if leg else TRABECULAR_BONE
    return table


#: Tissue set → material, covering every solid set of :mod:`workers.template.tissues`, the
#: ``skin`` shell set and the ``cortical_bone`` shell set on the bone surfaces.
DEFAULT_MATERIALS: dict[str, Material] = _default_materials()


def materials_to_json(materials: dict[str, Material]) -> str:
    """JSON text of a material table (tissue set → record, with the t/mm³ density added)."""
    return json.dumps({k: v.as_dict() for k, v in materials.items()}, indent=2)


def materials_from_json(text: str) -> dict[str, Material]:
    """Inverse of :func:`materials_to_json`."""
    raw = json.loads(text)
    out = {}
    for key, record in raw.items():
        record = dict(record)
        record.pop("density_t_per_mm3", None)
        out[key] = Material(**record)
    return out
