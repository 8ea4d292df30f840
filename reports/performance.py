"""Report section of figs. 5.18 and 5.19: robust performance against frequency."""

from __future__ import annotations

from .document import Figure, Paragraph, Plot, Section, Table
from .figures import magnitude_figure
from .layout import Case
from .thesis_numbers import RP_PEAK, RP_PEAK_FILTER

__all__ = ["performance_section", "analysis_summary"]


def analysis_summary(artifact) -> dict:
    """Peak, its frequency, mu agreement and violation bands of an analysis artifact."""
    p = artifact.payload
    return {"peak": p["peak"], "frequency": p["peak_frequency"], "mu": p["mu_peak"], "agreement": p["agreement"],
            "violations": [tuple(band) for band in p["violations"]], "holds": p["holds"]}


def _controllers(case: Case) -> list[tuple[str, str, float]]:
    """(group, label, filter cut-off) of every analyzed controller of the run."""
    found = [(name, f"{name}, this run's controller", case.link(name)["analyze"]["filter"])
             for name in case.linked("analyze")]
    if case.ran("thesis", "analyze"):
        found.append(("thesis", "thesis controller on (4.11)", case.config["analyze"]["filter"]))
    return found


def performance_section(case: Case) -> list[Section]:
    """|W1 S| + |W2 T| and mu(M1) against frequency, without and with the implementation filter."""
    controllers = _controllers(case)
    if not controllers:
        return []
    text = ("The robust performance condition (5.1) asks || |W1 S| + |W2 T| ||_inf < 1. It is computed twice: "
            "directly, and as the structured singular value of M1 (5.5) over the blocks (Delta, performance); for "
            "this rank-one structure the two agree exactly, and the table gives their largest difference.")
    if any(cutoff for _, _, cutoff in controllers):
        text += " Where a filter cut-off is configured, the loop is analyzed again with c/(s + c) in series with C (sec. 5.6)."
    if case.ran("thesis", "analyze"):
        text += " The thesis controller on (4.11) is recomputed beside this run's."
    blocks = [Paragraph(text)]
    rows = []
    for group, label, cutoff in controllers:
        for what, filtered in (("analysis", "none"), ("analysis-filter", f"{cutoff:g} rad/s")):
            artifact = case.artifact(group, what)
            if artifact is None:
                continue
            s = analysis_summary(artifact)
            bands = ", ".join(f"{lo:.3g}-{hi:.3g}" for lo, hi in s["violations"]) or "none"
            rows.append((label, filtered, f"{s['peak']:.4f}", f"{s['frequency']:.3g}", f"{s['mu']:.4f}",
                         f"{s['agreement']:.1e}", bands))
    caption = "Robust performance peaks"
    if case.thesis:
        caption += f" (thesis: {RP_PEAK[0]} without, {RP_PEAK_FILTER[0]} with the filter)"
    blocks.append(Table(caption, ("controller", "filter", "peak", "at rad/s", "mu(M1) peak", "|difference|",
                                  "bands > 1 (rad/s)"), tuple(rows), key="rp-peaks"))
    for what, fig in (("analysis", "5.18"), ("analysis-filter", "5.19")):
        curves = {}
        for group, label, _ in controllers:
            artifact = case.artifact(group, what)
            if artifact is not None:
                name = "thesis controller" if group == "thesis" else f"{group}, this run"
                dt = artifact.payload.get("dt")
                if dt:   # a digital design, analysed on the unit circle (its own grid, up to pi/dt)
                    name += f" ({1000 * dt:g} ms, unit circle)"
                curves[f"{name}: |W1 S| + |W2 T|"] = (artifact.arrays["omega"], artifact.arrays["direct"])
        if curves:
            caption = "Robust performance against frequency" + (" with the filter in the loop" if "filter" in what else "")
            if case.thesis:
                caption += f" (cf. thesis fig. {fig})"
            blocks.append(Figure(caption, Plot(magnitude_figure, (None, curves), {"ylabel": "|W1 S| + |W2 T|",
                                                                                   "bound": 1.0}), key=f"fig-rp-{what}"))
    return [Section("Robust performance", tuple(blocks), key="robust-performance")]
