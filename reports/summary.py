"""The report's opening summary (what ran, on which records, with what result) and its provenance."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .comparison import comparison_rows
from .document import Paragraph, Section, Table
from .layout import Case
from .learning import reference_text, trial_caption

__all__ = ["summary_section", "provenance_section"]


def summary_section(case: Case) -> list[Section]:
    """Links, records, stages, the headline result of each stage, and the thesis rows that differ."""
    links, comparison = case.links(), comparison_rows(case)
    blocks = []
    if links:
        blocks.append(Paragraph(
            f"Case '{case.config['case']['name']}': {len(links)} link{'s' if len(links) > 1 else ''} "
            f"({', '.join(links)}). Each link's stages ran on its own records with the controller the rig ran; "
            "the tables below say which."))
        rows = tuple((name, Path(case.link(name)["estimation"]).name or "-", Path(case.link(name)["validation"]).name or "-",
                      _controller(case.link(name)), _dt(case.link(name)), ", ".join(_stages(case, name)))
                     for name in links)
        blocks.append(Table("Links of the case", ("link", "estimation record", "validation record",
                                                  "controller during the experiments", "sample time", "stages"),
                            rows, key="summary-links"))
        blocks.append(Table("Results per link", ("link", "identification", "nominal model", "design", "simulation"),
                            tuple(_results(case, name) for name in links), key="summary-results"))
    if case.ran("arm", "adaptive"):
        blocks.append(Paragraph("Adaptive ILC (ch. 6) on the bundled 2-DOF arm model: variants "
                                + ", ".join(case.outputs["arm/adaptive"]) + "."))
    if comparison:
        differ = [r for r in comparison if not r.match]
        blocks.append(Paragraph(
            f"Against the thesis's numbers: {len(comparison) - len(differ)} of {len(comparison)} rows match within their "
            "tolerances (section 'Thesis vs this run')" + ("." if not differ else "; these differ: "
                                                             + "; ".join(r.quantity for r in differ) + ".")))
    return [Section("Summary", tuple(blocks), key="summary")] if blocks else []


def _stages(case: Case, name: str) -> list[str]:
    return [stage.split("/")[1] for stage in case.outputs if stage.startswith(f"{name}/")]


def _controller(link) -> str:
    text = link.get("controller") or "from the records' sidecar"
    if text.endswith((".json", ".mat")):
        text = Path(text).name
    return f"{text} ({link['discretization']})"


def _dt(link) -> str:
    return f"{1000 * link['dt']:g} ms" if link.get("dt") else "-"


def _results(case: Case, name: str) -> tuple[str, ...]:
    cells = []
    plant = case.artifact(name, "plant")
    cells.append("-" if plant is None else
                 f"order {plant.payload['selection']['order']}, validation fit {plant.payload['selection']['validation_fit']:.2f} %")
    nominal = case.artifact(name, "nominal")
    cells.append("-" if nominal is None else f"order {nominal.payload['order']}, DC gain "
                 f"{float(np.real(np.ravel(_array(nominal.payload['dc_reduced']))[0])):.4g}")
    controller = case.artifact(name, "controller")
    cells.append("-" if controller is None else
                 f"mu {controller.payload['mu_peak']:.4f} at order {controller.payload['order']} "
                 f"({'robust performance achieved' if controller.payload['rp_achieved'] else 'NOT achieved'})")
    variants = case.variants(name)
    trials = case.trials(name, variants[0]) if variants else None
    if trials is None:
        cells.append("-")
    else:
        rms = trials.payload["trials"]["rms"]
        cells.append(f"{reference_text(case.link(name)['simulate'])}, {trial_caption(case, name, variants[0])}: "
                     f"RMS {rms[0]:.4g} -> {rms[-1]:.4g} deg in {len(rms)} trials")
    return (name, *cells)


def _array(value):
    from ilcbase.artifacts import decode_array

    return decode_array(value) if isinstance(value, dict) else np.asarray(value)


def provenance_section(case: Case) -> list[Section]:
    """Package versions, configuration, input data hashes and run time per stage."""
    pipeline = case.document("pipeline")
    stages = pipeline.payload["stages"]
    blocks = [Table("Run time per stage (when the stage last ran; 'cached' stages were not rerun)",
                    ("stage", "status", "seconds"),
                    tuple((s["name"], s["status"], f"{s['ran_seconds']:.2f}") for s in stages), key="stage-times"),
              Table("Package versions", ("package", "version"),
                    tuple(sorted(pipeline.provenance.get("versions", {}).items())), key="versions")]
    inputs = {}
    for name in case.linked("identify"):
        plant = case.artifact(name, "plant")
        if plant is not None:
            for record in plant.provenance.get("inputs", {}).values():
                inputs[Path(record["path"]).name] = record["sha256"]
    if inputs:
        blocks.append(Table("Input records (SHA-256)", ("file", "sha256"), tuple(sorted(inputs.items())), key="inputs"))
    config = {k: v for k, v in case.config.items() if k != "source"}
    blocks.append(Paragraph(f"Configuration of the run ({case.config.get('source', 'unknown source')}): "
                            + json.dumps(config, sort_keys=True)))
    return [Section("Provenance", tuple(blocks), key="provenance")]
