"""Documents of the SWE → material personalisation: the mapping table and the archive record.

Issue 5 asks that "the mapping table is written into the archive so an engineer sees exactly which
measurement set which element set". :class:`MaterialMappingRow` is one line of that table (one
soft-tissue element set of the template); :class:`MaterialMappingDocument` is what goes into the
archive manifest and the job summary (rows, the per-region SWE statistics, the rules applied and
the warnings). Units are in the field names: SWE shear moduli in kPa as measured (seed 000 Table
A1), constitutive constants in MPa as the solvers take them (DESIGN.md, N–mm–s).
"""

from __future__ import annotations

import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, field_validator, model_validator

from schemas.inputs import SweRegion

#: ``how`` values of a row besides ``nearest:<region>`` (issue 5 contract).
MEASURED = "measured"
TABLE_1_DEFAULT = "table_1_default"
#: An unpersonalised forefoot pad: the template's default, the seed 000 Table A1 cohort mean of
#: the named site(s) (``workers.template.materials.COHORT_PAD_SITES``).
COHORT_DEFAULT = "table_a1_cohort_mean"
NEAREST_PREFIX = "nearest:"

_REGION_NAMES = "|".join(r.value for r in SweRegion)
# One region, or the "+"-joined regions whose means were averaged (pad_mth_2_3 ← MTH 1 and MTH 4).
_REGION_SPEC = rf"(?:{_REGION_NAMES})(?:\+(?:{_REGION_NAMES}))*"
_HOW = re.compile(rf"^(?:{MEASURED}|{TABLE_1_DEFAULT}|{COHORT_DEFAULT}|{NEAREST_PREFIX}{_REGION_SPEC})$")


class MaterialMappingRow(BaseModel):
    """One soft-tissue element set: which SWE measurement (if any) set its material, and the result.

    The first eleven fields are the issue 5 contract, in its order; the rest make the row readable
    on its own (the material model and name the exporters write, ν, and why the rule chose this
    source).
    """

    model_config = ConfigDict(frozen=True)

    tissue_set: str = Field(min_length=1, description="Element set of the template (workers.template.tissues)")
    swe_region: str | None = Field(
        default=None,
        pattern=rf"^{_REGION_SPEC}$",
        description="SWE region whose mean set μ; 'a+b' when the mean of two regions was used; None for defaults",
    )
    how: str = Field(description="'measured', 'nearest:<swe_region>', 'table_1_default' or 'table_a1_cohort_mean'")
    mean_kpa: FiniteFloat | None = Field(
        default=None, gt=0,
        description="Mean shear modulus used (kPa): the subject's measurement, or the Table A1 cohort mean")
    sd_kpa: FiniteFloat | None = Field(default=None, ge=0, description="Sample SD of the trials (kPa); None if unknown")
    n: int | None = Field(default=None, ge=1, description="Trials behind the mean; None if not known")
    mu_mpa: FiniteFloat = Field(gt=0, description="Initial shear modulus of the set's material (Ogden μ), MPa")
    alpha: FiniteFloat | None = Field(default=None, description="First-order Ogden exponent α; None if not Ogden")
    d1_per_mpa: FiniteFloat | None = Field(default=None, ge=0, description="Ogden D1 = 2/K0 (1/MPa); None if not Ogden")
    template_mu_mpa: FiniteFloat = Field(gt=0, description="Initial shear modulus of the template's material, MPa")
    ratio_to_template: FiniteFloat = Field(gt=0, description="mu_mpa / template_mu_mpa")
    poisson: FiniteFloat = Field(ge=0, lt=0.5, description="Initial Poisson's ratio ν (D1 follows from μ and ν)")
    model: str = Field(description="Constitutive model of the material: ogden, mooney_rivlin, ...")
    material_name: str = Field(min_length=1, description="Name of the material record the exporters write")
    note: str = Field(default="", description="Why this source was chosen (the rule and its reason)")

    @field_validator("how")
    @classmethod
    def _known_how(cls, value: str) -> str:
        if not _HOW.match(value):
            raise ValueError(f"how must be 'measured', 'nearest:<swe region>', 'table_1_default' or "
                             f"'{COHORT_DEFAULT}', got {value!r}")
        return value

    @model_validator(mode="after")
    def _how_matches_source(self) -> "MaterialMappingRow":
        # A row that says "measured" must name the measurement, and a default must not pretend to
        # have one: the table is only useful to an engineer if these can be trusted.
        if self.how == TABLE_1_DEFAULT:
            if self.swe_region is not None or self.mean_kpa is not None:
                raise ValueError("a table_1_default row has no SWE region and no measured mean")
        else:
            if self.swe_region is None or self.mean_kpa is None:
                raise ValueError(f"a {self.how!r} row needs swe_region and mean_kpa")
            if self.how == MEASURED and "+" in self.swe_region:
                raise ValueError("a 'measured' row comes from one region; a mean of regions is 'nearest:a+b'")
            if self.how.startswith(NEAREST_PREFIX) and self.how[len(NEAREST_PREFIX):] != self.swe_region:
                raise ValueError(f"how {self.how!r} does not name swe_region {self.swe_region!r}")
        return self

    @property
    def swe_regions(self) -> list[SweRegion]:
        """The region(s) behind the row (two for a mean of regions), empty for a default."""
        return [SweRegion(part) for part in self.swe_region.split("+")] if self.swe_region else []


class SweRegionUse(BaseModel):
    """One SWE region as the materials stage used it: its statistics and the sets it set."""

    model_config = ConfigDict(frozen=True)

    region: SweRegion
    measured: bool
    mean_kpa: float | None = None
    sd_kpa: float | None = None
    n: int | None = None
    min_kpa: float | None = None
    max_kpa: float | None = None
    source: str | None = Field(default=None, description="'trials' (aggregated here) or 'mean_sd' (as uploaded)")
    used_by: list[str] = Field(default_factory=list, description="Tissue sets whose μ came from this region")


class MaterialMappingDocument(BaseModel):
    """The SWE mapping as written into the archive manifest and the job summary."""

    model_config = ConfigDict(frozen=True)

    kind: Literal["swe_material_mapping"] = "swe_material_mapping"
    version: Literal[1] = 1
    swe_provided: bool
    plausible_range_kpa: tuple[float, float]
    rules: list[str] = Field(description="The mapping rules applied, with their sources")
    regions: list[SweRegionUse]
    rows: list[MaterialMappingRow]
    warnings: list[str] = Field(default_factory=list)
