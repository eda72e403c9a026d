"""The clinical gait report's content, collected from plain documents (issue 7 "Report").

:func:`build_report_content` turns a gait metrics document (``schemas.gait``, written by
``workers.gait.metrics``) and, when given, the personalise pipeline's documents (job summary's
subject, ``results/quality.json``, ``results/material_mapping.json``), the model and the
per-element pressures into a :class:`ReportContent`: an ordered list of sections made of text,
tables and PNG figures. The HTML and PDF writers (``workers.report.html``/``.pdf``) only lay that
out, so both formats always say the same thing.

Figures reuse ``workers.gait.plots`` (phase pressure maps, COP path, regional peaks vs Table 3)
and ``workers.template.render.render_views`` (foot renders with landmarks); only the plots those
modules do not have (the annotated peak-pressure map and the strain-by-phase chart) are drawn here.

Validation status
-----------------
No solver is validated yet: :data:`VALIDATED_SOLVERS` is empty until a solver has been checked
against seed 000 Table 3 and the FE model (issue 7 asks for 15 % on regional peaks and 10 mm RMS
on the COP). The status line is therefore "NOT VALIDATED" and, from the numbers of the document,
says how many regional peaks fall inside a literature corridor and how far the largest one lies
above the corridors, so that a reader cannot miss that the pressures are not yet trustworthy.
"""

from __future__ import annotations

import platform
import tempfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from schemas.materials import COHORT_DEFAULT, TABLE_1_DEFAULT
from workers.gait.loading import PHASES
from workers.gait.metrics import LITERATURE_STUDIES, PLANTAR_REGIONS, TABLE_3_KPA, TABLE_3_STUDIES

#: Solver name → evidence of its validation (none yet; see the module docstring).
VALIDATED_SOLVERS: dict[str, str] = {}

from workers.report.document import (FAR_ABOVE_FACTOR, PHASE_TITLES, REGION_TITLES, STUDY_SHORT, Cell, Figure,
                                     FigureGrid, ReportContent, Section, Table, Text, corridor, fmt, mean_sd)
from workers.report.figures import (PlotMetrics, mathtext_safe, plot_metrics, plot_peak_map, plot_strain,
                                    plot_to_png, strain_table)


# --- sections ----------------------------------------------------------------------------------


def _validation(document: dict) -> dict:
    table = document["table_3"]
    solver = document["solver"]
    inside = [r for r in PLANTAR_REGIONS if table[r]["inside_literature"]]
    ratios = {}
    for region in PLANTAR_REGIONS:
        upper = max(m + s for m, s in (corridor(st, region) for st in LITERATURE_STUDIES))
        ratios[region] = table[region]["simulated_kpa"] / upper
    worst = max(ratios, key=ratios.get)
    worst_upper = table[worst]["simulated_kpa"] / ratios[worst]
    validated = solver in VALIDATED_SOLVERS
    if validated:
        line = f"Validation status: VALIDATED — {VALIDATED_SOLVERS[solver]}."
    else:
        line = (f"Validation status: NOT VALIDATED — the {solver} solver has not passed the checks against seed 000 "
                f"Table 3 and against the finite-element solver on the same model. ")
        if ratios[worst] > FAR_ABOVE_FACTOR:
            line += (f"Its regional peak pressures are currently far above the literature corridors: "
                     f"{len(inside)} of {len(PLANTAR_REGIONS)} regions lie inside at least one corridor, and the "
                     f"{REGION_TITLES[worst]} peak ({table[worst]['simulated_kpa']:.0f} kPa) is "
                     f"{ratios[worst]:.1f}× the highest corridor bound ({worst_upper:.0f} kPa). ")
        else:
            line += (f"{len(inside)} of {len(PLANTAR_REGIONS)} regional peaks lie inside at least one literature "
                     f"corridor. ")
        line += "Do not base clinical decisions on these pressures."
    return {"status": "validated" if validated else "not_validated", "line": line, "solver": solver,
            "regions_inside_literature": inside, "ratio_to_highest_corridor_bound": ratios,
            "worst_region": worst}


def _normalise_subject(subject: dict | None) -> tuple[dict, list, dict]:
    """(subject fields, inputs list, job context) from a subject dict or a whole job summary."""
    if not subject:
        return {}, [], {}
    subject = dict(subject)
    context: dict = {}
    if isinstance(subject.get("subject"), dict):  # a job summary (results/summary.json)
        context = {k: v for k, v in subject.items() if k != "subject"}
        inputs = subject.get("inputs", [])
        subject = dict(subject["subject"])
        subject.setdefault("inputs", inputs)
    inputs = subject.pop("inputs", []) or []
    return subject, list(inputs), context


SUBJECT_LABELS = {"external_id": "Subject", "id": "Subject record", "side": "Side", "sex": "Sex",
                  "age_years": "Age (years)", "height_cm": "Height (cm)", "mass_kg": "Body mass (kg)",
                  "model": "Model"}


def _subject_section(document: dict, subject: dict, inputs: list, context: dict, model, material_mapping,
                     quality, validation: dict) -> Section:
    section = Section("subject", "Subject summary and inputs used")
    section.blocks.append(Text(validation["line"], tone="good" if validation["status"] == "validated" else "bad"))
    rows = [[Cell(SUBJECT_LABELS.get(k, k.replace("_", " "))), Cell(fmt(v))] for k, v in subject.items()
            if not isinstance(v, (dict, list))]
    if rows:
        section.blocks.append(Table(["Field", "Value"], rows, "Subject (pseudonymous, as recorded for the job)"))
    used = [[Cell("Gait loading"), Cell(str(document["source"]))],
            [Cell("Body mass used for the loading"), Cell(fmt(document["body_mass_kg"], 1, " kg"))],
            [Cell("Walking speed / stance duration"),
             Cell(f"{fmt(document['speed_m_s'], 2, ' m/s')} / {fmt(document['stance_s'], 3, ' s')}")],
            [Cell("Frames simulated"), Cell(fmt(document["n_frames"]))],
            [Cell("Solver"), Cell(str(document["solver"]))]]
    if model is not None:
        used.append([Cell("Foot model"), Cell(f"level {model.level}, {len(model.nodes):,} nodes, {len(model.tets):,} "
                                             f"tetrahedra, template {str(model.content_hash)[:12]}")])
    template = context.get("template")
    if isinstance(template, dict) and template.get("content_hash"):
        used.append([Cell("Template of the personalisation"),
                     Cell(f"level {template.get('level')}, {str(template['content_hash'])[:12]}")])
    method = (context.get("options") or {}).get("method")
    if method:
        used.append([Cell("Personalisation method"), Cell(str(method))])
    used.append([Cell("SWE shear moduli"), Cell("given (see 'SWE values and mapped materials')" if material_mapping
                                                else "not given: template (seed 000 Table 1) materials",
                                                None if material_mapping else "warn")])
    used.append([Cell("Morph quality"), Cell("given (see 'Morph quality')" if quality
                                             else "not given: no personalised morph for this report",
                                             None if quality else "warn")])
    for item in inputs:
        if isinstance(item, dict):
            name = item.get("filename") or item.get("name") or "input"
            detail = ", ".join(str(item[k]) for k in ("kind", "detected_format") if item.get(k))
            sha = item.get("sha256")
            used.append([Cell(f"Uploaded file: {name}"),
                         Cell(detail + (f" (sha256 {str(sha)[:12]}…)" if sha else ""))])
        else:
            used.append([Cell("Uploaded file"), Cell(str(item))])
    section.blocks.append(Table(["Input", "Used"], used, "Inputs used by this report"))
    return section


def _renders_section(model, subject_id: str) -> Section:
    from workers.template.render import render_views

    title = mathtext_safe(f"PodoTwin foot model — {subject_id}" if subject_id else "PodoTwin foot model")
    with tempfile.TemporaryDirectory() as tmp:
        paths = render_views(model, tmp, size_px=900, title=title)
        views = [Figure(f"render_{p.stem.removeprefix('template_')}", p.stem.removeprefix("template_").capitalize() +
                        " view", "", p.read_bytes()) for p in paths]
    section = Section("renders", "Foot renders with landmarks")
    section.blocks.append(Text(f"Medial, lateral, plantar and dorsal views of the model the simulation used: bones "
                               f"opaque, skin translucent, skin landmarks blue and bone landmarks red "
                               f"({len(model.landmarks)} landmarks); the plantar view colours the seven regions of "
                               f"seed 000 Table 3."))
    section.blocks.append(FigureGrid(views, columns=2))
    return section


def _pressure_section(metrics: PlotMetrics, elements) -> Section:
    from workers.gait.plots import plot_phase_pressure_maps

    section = Section("pressure", "Plantar pressure maps")
    phases = metrics.document["phases"]
    frames = ", ".join(f"{PHASE_TITLES[ph]} frame {phases[ph]['frame']}" for ph in PHASES)
    section.blocks.append(Figure("pressure_phases", "Plantar pressure at the four phases",
                                 f"Pressure per plantar element at the representative frame of each phase ({frames}); "
                                 f"colour map viridis, kPa.",
                                 plot_to_png(plot_phase_pressure_maps, metrics, elements)))
    section.blocks.append(Figure("pressure_peak", "Peak-pressure map",
                                 "Largest pressure of each element over the whole stance on the footprint outline "
                                 "(convex hull of the skin projected on the ground); each region's peak is named.",
                                 plot_peak_map(metrics, elements)))
    table = metrics.document["regions"]
    rows = [[Cell(REGION_TITLES[r])] + [Cell(fmt(table[r]["pressure_at_phase_frame_kpa"][ph], 0)) for ph in PHASES]
            for r in PLANTAR_REGIONS]
    section.blocks.append(Table(["Region"] + [f"{PHASE_TITLES[ph]} (kPa)" for ph in PHASES], rows,
                                "Regional peak pressure at the representative frame of each phase"))
    return section


def _cop_section(metrics: PlotMetrics, elements) -> Section:
    from workers.gait.plots import plot_cop_path

    pct_from_heel = " % of foot length from the heel"
    cop = metrics.document["cop"]
    section = Section("cop", "Centre of pressure path")
    if elements is not None and metrics.pressure_mpa is not None:
        section.blocks.append(Figure("cop_path", "COP path on the footprint",
                                     "Centre of pressure (seed 000 eq. 2.1) over stance on the peak-pressure map; "
                                     "circle: heel strike, square: toe-off.",
                                     plot_to_png(plot_cop_path, metrics, elements)))
    else:
        section.blocks.append(Text("No per-element pressures were given, so the COP is reported by its figures only."))
    rows = [[Cell("Weighting"), Cell("element force p·A (eq. 2.1 for equal elements)" if cop["weighting"] == "force"
                                     else "pressure (eq. 2.1 as printed)")],
            [Cell("Path length"), Cell(fmt(cop["path_length_mm"], 0, " mm"))],
            [Cell("Start (heel strike)"), Cell(fmt(cop["start_pct_foot_length"], 0, pct_from_heel))],
            [Cell("End (toe-off)"), Cell(fmt(cop["end_pct_foot_length"], 0, pct_from_heel))],
            [Cell("Foot length"), Cell(fmt(cop["foot_length_mm"], 1, " mm"))]]
    section.blocks.append(Table(["COP", "Value"], rows, "Centre of pressure path"))
    return section


def _table3_section(metrics: PlotMetrics, validation: dict) -> Section:
    from workers.gait.plots import plot_regional_peaks

    document = metrics.document
    section = Section("table3", "Regional peak pressures against seed 000 Table 3")
    section.blocks.append(Text(validation["line"], tone="good" if validation["status"] == "validated" else "bad"))
    studies = list(TABLE_3_KPA)
    rows = []
    for region in PLANTAR_REGIONS:
        comparison = document["table_3"][region]
        row = [Cell(REGION_TITLES[region]), Cell(fmt(comparison["simulated_kpa"], 0))]
        for study in studies:
            mean, sd = corridor(study, region)
            inside = comparison["studies"][study]["inside"]
            mark = "" if inside is None else (" · in" if inside else " · out")
            row.append(Cell(mean_sd(mean, sd) + mark, None if inside is None else ("good" if inside else "bad")))
        n_in = len(comparison["inside_literature"])
        row.append(Cell(f"{n_in}/{len(LITERATURE_STUDIES)}", "good" if n_in else "bad"))
        rows.append(row)
    section.blocks.append(Table(["Region", "This model (kPa)"] + [STUDY_SHORT[s] for s in studies] + ["In literature"],
                                rows, "Peak plantar pressure over stance (kPa); Table 3 as mean ± SD per study, "
                                      "'in' when the value lies within mean ± SD; the seed 000 model has a single "
                                      "value."))
    refs = "; ".join(f"{STUDY_SHORT[s]}: {TABLE_3_STUDIES[s]}" for s in studies)
    section.blocks.append(Text(f"Sources (seed 000 Table 3): {refs}."))
    section.blocks.append(Figure("regional_peaks", "Regional peaks against the Table 3 corridors",
                                 "Bars: Table 3 means with SD whiskers per study and this model; in/out marks against "
                                 "the literature corridors (Bryant, Putti, Maetzler).",
                                 plot_to_png(plot_regional_peaks, metrics)))
    return section


def _strain_section(document: dict) -> Section | None:
    strain = document.get("strain_by_phase")
    if not strain:
        return None
    columns, table = strain_table(strain)
    section = Section("strain", "Deep-tissue strain by phase")
    note = ("Peak compressive strain per region over the frames of each phase (0 % = unloaded). ")
    if str(document["solver"]).startswith("fast"):
        note += ("The fast elastic-foundation solver reports the compression d/h of the whole soft-tissue column "
                 "between skin and bone, not a local strain inside the deep tissue; it is therefore an average over "
                 "the column's depth.")
    section.blocks.append(Text(note))
    rows = [[Cell(PHASE_TITLES[ph])] + [Cell(fmt(None if table[ph].get(c) is None else 100.0 * table[ph][c], 1))
                                        for c in columns] for ph in PHASES]
    section.blocks.append(Table(["Phase"] + [f"{REGION_TITLES.get(c, c)} (%)" for c in columns], rows,
                                "Peak compressive strain (%) per phase and region"))
    section.blocks.append(Figure("strain_by_phase", "Strain by phase", "Peak compressive strain per region and phase.",
                                 plot_strain(columns, table)))
    return section


def _materials_section(mapping: dict) -> Section:
    section = Section("materials", "SWE values and mapped materials")
    swe_rows = []
    for r in mapping.get("regions", []):
        swe_rows.append([Cell(str(r.get("region", "")).replace("_", " ")),
                         Cell(fmt(r.get("mean_kpa"), 1)), Cell(fmt(r.get("sd_kpa"), 1)), Cell(fmt(r.get("n"))),
                         Cell("yes" if r.get("measured") else "no", None if r.get("measured") else "warn"),
                         Cell(", ".join(r.get("used_by") or []) or "—")])
    if swe_rows:
        low, high = mapping.get("plausible_range_kpa", [None, None])
        section.blocks.append(Table(["SWE region", "Mean (kPa)", "SD (kPa)", "n", "Measured", "Used by tissue sets"], swe_rows,
                                    f"Shear-wave elastography shear moduli (seed 000 Table A1 regions); plausible "
                                    f"range {fmt(low, 0)}–{fmt(high, 0)} kPa"))
    mat_rows = []
    for r in mapping.get("rows", []):
        how = str(r.get("how", ""))
        mat_rows.append([Cell(str(r.get("tissue_set", ""))), Cell(str(r.get("model", ""))),
                         Cell(fmt(None if r.get("mu_mpa") is None else 1000.0 * r["mu_mpa"], 2)),
                         Cell(fmt(r.get("alpha"), 2)), Cell(fmt(r.get("poisson"), 3)),
                         Cell(how.replace("_", " "), "warn" if how in (TABLE_1_DEFAULT, COHORT_DEFAULT) else None),
                         Cell(str(r.get("note", "")))])
    if mat_rows:
        section.blocks.append(Table(["Tissue set", "Law", "μ (kPa)", "α", "ν", "How", "Note"], mat_rows,
                                    "Materials of the model's tissue sets (first-order Ogden for the soft tissue) and what set each"))
    if not swe_rows and not mat_rows:
        section.blocks.append(Text("The material mapping document holds no rows."))
    return section


QUALITY_ROWS = (  # label, path in the quality report, digits
    ("Inverted elements", ("n_inverted",), 0), ("Degenerate elements", ("n_degenerate",), 0),
    ("Scan → skin mean / p95 / max (mm)", ("scan_to_skin_mm",), 2),
    ("Skin → scan mean / p95 / max (mm)", ("skin_to_scan_mm",), 2),
    ("Total volume change (%)", ("total_volume_change_pct",), 2),
    ("Min dihedral before → after (°)", ("elements", "*", "min_dihedral_deg"), 1),
    ("Radius ratio p1 before → after", ("elements", "*", "radius_ratio_p1"), 3),
    ("Bone–bone / bone–skin intersections", ("intersections",), 0),
    ("Control points (skin / shape / bone)", ("control_points",), 0),
    ("Control-point residual max (mm)", ("control_point_residual_mm", "max"), 3),
    ("Kriging condition number", ("kriging_condition_number",), 0), ("Nugget (mm)", ("nugget_mm",), 1),
)


def _quality_value(report: dict, path: tuple, digits: int) -> Cell:
    if path[0] == "elements":
        e = report.get("elements", {})
        values = [e.get(k, {}).get(path[2]) for k in ("before", "after")]
        return Cell(" → ".join(fmt(v, digits) for v in values))
    value: Any = report
    for key in path:
        value = value.get(key) if isinstance(value, dict) else None
    if isinstance(value, dict) and {"mean", "p95", "max"} <= set(value):
        return Cell(" / ".join(fmt(value[k], digits) for k in ("mean", "p95", "max")))
    if isinstance(value, dict) and "n_bone_bone" in value:
        bad = value["n_bone_bone"] or value["n_bone_skin"]
        return Cell(f"{value['n_bone_bone']} / {value['n_bone_skin']}", "bad" if bad else "good")
    if isinstance(value, dict):
        return Cell(" / ".join(fmt(value.get(k)) for k in ("skin", "shape", "bone")))
    if path[0] in ("n_inverted", "n_degenerate") and value is not None:
        return Cell(fmt(value), "bad" if value else "good")
    return Cell(fmt(value, digits))


def _quality_section(quality: dict) -> Section:
    # results/quality.json holds one report per model variant (optical, mri); a bare report is one variant.
    per_variant = all(isinstance(v, dict) and "n_inverted" in v for v in quality.values())
    variants = quality if per_variant else {"model": quality}
    section = Section("quality", "Morph quality")
    rows = [[Cell(label)] + [_quality_value(report, path, digits) for report in variants.values()]
            for label, path, digits in QUALITY_ROWS]
    section.blocks.append(Table(["Check"] + list(variants), rows,
                                "Quality of the personalised (morphed) mesh, results/quality.json"))
    return section


def _versions() -> list[tuple[str, str]]:
    from importlib import metadata

    out = [("Python", platform.python_version())]
    for package in ("podotwin", "numpy", "scipy", "matplotlib", "reportlab", "jinja2"):
        try:
            out.append((package, metadata.version(package)))
        except metadata.PackageNotFoundError:
            out.append((package, "not installed"))
    return out


def _method_section(document: dict, model, omitted: list[str]) -> Section:
    section = Section("method", "Method and version notes")
    fb = document["force_balance"]
    notes = [
        f"Solver: {document['solver']}. The fast solver is a reduced-order elastic-foundation model "
        "(workers/gait/foundation.py): each plantar skin triangle carries a column of first-order Ogden soft tissue "
        "from skin to bone, the skeleton is rearfoot, forefoot and toes with midfoot and MTP springs, posed by the "
        "foot–ground angle series; each frame balances the vertical GRF with friction μ = 0.6.",
        f"Loading: {document['source']}.",
        f"Regional peaks: maximum over the region's elements and the stance frames; contact where the pressure exceeds "
        f"{document['contact_threshold_kpa']:g} kPa. COP: seed 000 eq. 2.1 ({document['cop']['weighting']} weighting). "
        f"Phases end at the GRF events (first peak, valley, second peak, toe-off).",
        f"Force balance: largest relative error {'—' if fb['max_relative_error'] is None else format(fb['max_relative_error'], '.2g')} against the {fb['basis']} GRF "
        f"(tolerance {fb['tolerance']:g}; {'within' if fb['within_tolerance'] else 'NOT within'} tolerance).",
        "Literature corridors: seed 000 Table 3 (regional peak plantar pressure of gait, mean ± SD per study).",
    ]
    if omitted:
        notes.append("Not in this report (no data given): " + "; ".join(omitted) + ".")
    for warning in document.get("warnings", []):
        notes.append(f"Warning: {warning}")
    section.blocks += [Text(n, tone="warn" if n.startswith("Warning") else None) for n in notes]
    rows = [[Cell(k), Cell(v)] for k, v in _versions()]
    rows.append([Cell("Gait metrics schema"), Cell(str(document.get("schema_version")))])
    if model is not None:
        rows.append([Cell("Template content hash"), Cell(str(model.content_hash))])
    section.blocks.append(Table(["Component", "Version"], rows, "Software versions"))
    return section


def build_report_content(metrics_document: dict, *, subject: dict | None = None, quality: dict | None = None,
                         material_mapping: dict | None = None, elements=None, model=None, pressure_mpa=None,
                         loading=None) -> ReportContent:
    """Collect the report's sections from plain documents.

    Parameters
    ----------
    metrics_document : dict
        ``results/gait_metrics.json`` (``schemas.gait.GaitMetricsDocument``); validated here.
    subject : dict, optional
        The job's subject (``external_id``, ``height_cm``, ``mass_kg``, ``side``…), optionally with an
        ``inputs`` list (the job's ``inputs.json`` entries or file names), or a whole job summary
        (``results/summary.json``, whose ``subject`` is used).
    quality : dict, optional
        ``results/quality.json`` (variant → morph report, or one report).
    material_mapping : dict, optional
        ``results/material_mapping.json``.
    elements : PlantarElements, optional
        The ground-contact elements of the pressures; with ``pressure_mpa`` gives the pressure maps
        and the COP figure.
    model : TemplateModel, optional
        The foot model, for the renders with landmarks.
    pressure_mpa : (T, E) array, optional
        Pressure per frame and element (``GaitMetrics.pressure_mpa``, or ``results/pressure.npz``).
    loading : GaitLoading, optional
        For the phase frame times; rebuilt from the document when absent.

    Returns
    -------
    ReportContent
    """
    from schemas.gait import GaitMetricsDocument

    document = GaitMetricsDocument.model_validate(metrics_document).model_dump(mode="json")
    if (elements is None) != (pressure_mpa is None):
        raise ValueError("elements and pressure_mpa go together (the pressure maps need both)")
    if pressure_mpa is not None and np.shape(pressure_mpa) != (document["n_frames"], elements.n_elements):
        raise ValueError(f"pressure_mpa must be ({document['n_frames']}, {elements.n_elements}), "
                         f"got {np.shape(pressure_mpa)}")
    fields, inputs, context = _normalise_subject(subject)
    subject_id = str(fields.get("external_id") or fields.get("id") or "")
    validation = _validation(document)
    metrics = plot_metrics(document, pressure_mpa, loading)
    omitted = []
    sections = [_subject_section(document, fields, inputs, context, model, material_mapping, quality, validation)]
    if model is not None:
        sections.append(_renders_section(model, subject_id))
    else:
        omitted.append("foot renders (no model)")
    if elements is not None:
        sections.append(_pressure_section(metrics, elements))
    else:
        omitted.append("pressure maps (no per-element pressures)")
    sections.append(_cop_section(metrics, elements))
    sections.append(_table3_section(metrics, validation))
    strain = _strain_section(document)
    if strain is not None:
        sections.append(strain)
    else:
        omitted.append("deep-tissue strain (the solver reported none)")
    if material_mapping:
        sections.append(_materials_section(material_mapping))
    else:
        omitted.append("SWE values and mapped materials (no SWE given)")
    if quality:
        sections.append(_quality_section(quality))
    else:
        omitted.append("morph quality (no personalised morph)")
    sections.append(_method_section(document, model, omitted))
    title = "PodoTwin gait report" + (f" — {subject_id}" if subject_id else "")
    return ReportContent(title=title, subject_id=subject_id,
                         generated_utc=datetime.now(timezone.utc).replace(microsecond=0).isoformat(),
                         validation=validation, sections=sections)


def write_figures(content: ReportContent, out_dir: str | Path) -> list[Path]:
    """Write every figure of ``content`` as ``<name>.png`` in ``out_dir`` (created); the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for figure in content.figures:
        path = out / f"{figure.name}.png"
        path.write_bytes(figure.png)
        paths.append(path)
    return paths
