"""The "thesis vs this run" table and the provenance section."""

from __future__ import annotations

import json

import numpy as np

from ilcbase.artifacts import decode_system

from .document import Paragraph, Section, Table
from .identification import polynomial
from .layout import TRIAL_VARIANTS, Case
from .performance import analysis_summary
from .thesis_numbers import (BEST_FIT, CONTROLLER_ORDER, REDUCED_DC_GAIN, REDUCED_MODELS, RP_PEAK,
                             RP_PEAK_FILTER, RP_VIOLATION_BAND)

__all__ = ["comparison_rows", "comparison_section", "provenance_section"]


def comparison_rows(case: Case, links: list[int]) -> list[tuple[str, str, str, str]]:
    """(quantity, where in the thesis, thesis value, this run's value), from the artifacts only."""
    rows = []
    for link in links:
        group = f"link{link}"
        plant = case.artifact(group, "plant")
        fit, order, table = BEST_FIT[link]
        if plant is not None:
            sel = plant.payload["selection"]
            rows.append((f"link {link}: best fit %", table, f"{fit} (order {order})",
                         f"{sel['validation_fit']:.4f} (order {sel['order']}, validation)"))
        nominal = case.artifact(group, "nominal")
        num, den, eq = REDUCED_MODELS[link]
        if nominal is not None:
            tf = decode_system(nominal.payload["tf"])
            rows.append((f"link {link}: reduced model", eq, f"({polynomial(num)}) / ({polynomial(den)})",
                         f"({polynomial(tf.num[0][0])}) / ({polynomial(tf.den[0][0])})"))
            rows.append((f"link {link}: reduced model DC gain", eq, f"{REDUCED_DC_GAIN[link]:.5g}",
                         f"{float(np.real(tf.dcgain())):.5g}"))
        controller = case.artifact(group, "controller")
        if controller is not None:
            p = controller.payload
            rows.append((f"link {link}: robust performance peak, designed controller", RP_PEAK[2],
                         f"{RP_PEAK[0]} (link 2)", f"{p['mu_peak']:.5f} (order {p['order']}; full order "
                         f"{p['full_order']}: {p['mu_peak_full']:.5f})"))
            rows.append((f"link {link}: controller order after reduction", CONTROLLER_ORDER[1],
                         f"{CONTROLLER_ORDER[0]} (link 2)", str(p["order"])))
        filtered = case.artifact(group, "analysis-filter")
        if filtered is not None:
            s = analysis_summary(filtered)
            rows.append((f"link {link}: peak with the 10 rad/s filter", RP_PEAK_FILTER[1], f"{RP_PEAK_FILTER[0]} (link 2)",
                         f"{s['peak']:.5f}"))
    rows += _thesis_controller_rows(case)
    rows += _learning_rows(case)
    return rows


def _thesis_controller_rows(case: Case) -> list[tuple[str, str, str, str]]:
    rows = []
    plain, filtered = case.artifact("thesis", "analysis"), case.artifact("thesis", "analysis-filter")
    if plain is not None:
        s = analysis_summary(plain)
        rows.append(("thesis controller on (4.11): peak", RP_PEAK[2], f"{RP_PEAK[0]} at about {RP_PEAK[1]} rad/s",
                     f"{s['peak']:.5f} at {s['frequency']:.3g} rad/s (mu: {s['mu']:.5f})"))
    if filtered is not None:
        s = analysis_summary(filtered)
        lo, hi = RP_VIOLATION_BAND[0]
        bands = ", ".join(f"{a:.3g}-{b:.3g}" for a, b in s["violations"]) or "none"
        rows.append(("thesis controller with the filter: peak", RP_PEAK_FILTER[1], f"{RP_PEAK_FILTER[0]}",
                     f"{s['peak']:.5f} at {s['frequency']:.3g} rad/s"))
        rows.append(("... violated between (rad/s)", RP_VIOLATION_BAND[1], f"about {lo:g}-{hi:g}", bands))
    return rows


def _learning_rows(case: Case) -> list[tuple[str, str, str, str]]:
    rows = []
    claims = {"thesis": "agrees with (5.2)", "unity": "converges to zero", "high": "converges to a higher non-zero value",
              "filter": "converges on the rig (figs. 5.15, 5.16)", "truth": "not simulated in the thesis"}
    for name, claim in claims.items():
        artifact = case.trials("link2", name)
        if artifact is None:
            continue
        t = artifact.payload["trials"]
        limit = "" if t.get("limit_rms") is None else f", limit (5.2) {t['limit_rms']:.4g}"
        best = int(np.argmin(t["rms"]))
        lowest = "" if best == len(t["rms"]) - 1 else f" (lowest {t['rms'][best]:.4g} at trial {best + 1})"
        rows.append((f"robust ILC, {TRIAL_VARIANTS[name]}: RMS error", "sec. 5.5", claim,
                     f"{t['rms'][0]:.4g} -> {t['rms'][-1]:.4g} after {len(t['rms'])} trials{lowest}{limit}"))
    for name in ("sgn", "filtered"):
        artifact = case.adaptive(name)
        if artifact is not None:
            rms = np.asarray(artifact.payload["adaptive"]["rms"])
            rows.append((f"adaptive ILC ({name}): RMS error, last / first trial", "sec. 6.2, fig. 6.3", "decreases",
                         f"link 1 {100 * rms[-1, 0] / rms[0, 0]:.1f} %, link 2 {100 * rms[-1, 1] / rms[0, 1]:.1f} %"))
    return rows


def comparison_section(case: Case, links: list[int]) -> Section:
    rows = comparison_rows(case, links)
    return Section("Thesis vs this run", (
        Paragraph("Each number the thesis reports, beside the value of this run (read from the run's artifacts). "
                  "The thesis identified its models on the physical rig; this run's records come from the virtual "
                  "rig with the thesis's identified plants (4.4), (4.5) as truth."),
        Table("Thesis vs this run", ("quantity", "thesis", "thesis value", "this run"), tuple(rows), key="thesis-vs-run-table"),
    ), key="thesis-vs-run")


def provenance_section(case: Case) -> Section:
    """Package versions, configuration, input data hashes and run time per stage."""
    blocks = []
    pipeline = case.document("pipeline")
    if pipeline is not None:
        stages = pipeline.payload["stages"]
        blocks.append(Table("Run time per stage (when the stage last ran; 'cached' stages were not rerun)",
                            ("stage", "status", "seconds"),
                            tuple((s["name"], s["status"], f"{s['ran_seconds']:.2f}") for s in stages), key="stage-times"))
        versions = pipeline.provenance.get("versions", {})
        blocks.append(Table("Package versions", ("package", "version"), tuple(sorted(versions.items())),
                            key="versions"))
    inputs = {}
    for link in case.links():
        plant = case.artifact(f"link{link}", "plant")
        if plant is not None:
            for name, record in plant.provenance.get("inputs", {}).items():
                inputs[record["path"].rsplit("/", 1)[-1]] = record["sha256"]
    if inputs:
        blocks.append(Table("Input data (SHA-256)", ("file", "sha256"), tuple(sorted(inputs.items())), key="inputs"))
    config = case.document("config")
    if config is not None:
        blocks.append(Paragraph("Configuration of the run: " + json.dumps(config.payload, sort_keys=True)))
    if not blocks:
        blocks.append(Paragraph("No pipeline record in this directory."))
    return Section("Provenance", tuple(blocks), key="provenance")
