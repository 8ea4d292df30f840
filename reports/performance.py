"""Report section of figs. 5.18 and 5.19: robust performance against frequency."""

from __future__ import annotations

from .document import Figure, Paragraph, Section, Table
from .figures import magnitude_figure
from .layout import Case

__all__ = ["performance_section", "analysis_summary"]


def analysis_summary(artifact) -> dict:
    """Peak, its frequency, mu agreement and violation bands of an analysis artifact."""
    p = artifact.payload
    return {"peak": p["peak"], "frequency": p["peak_frequency"], "mu": p["mu_peak"], "agreement": p["agreement"],
            "violations": [tuple(band) for band in p["violations"]], "holds": p["holds"]}


def performance_section(case: Case, links: list[int]) -> Section:
    """|W1 S| + |W2 T| and mu(M1) against frequency, without and with the implementation filter."""
    blocks = [Paragraph(
        "The robust performance condition (5.1) asks || |W1 S| + |W2 T| ||_inf < 1. It is computed twice: "
        "directly, and as the structured singular value of M1 (5.5) over the blocks (Delta, performance); for "
        "this rank-one structure the two agree exactly, and the table gives their largest difference. The "
        "thesis controller on (4.11) is recomputed beside ours.")]
    rows = []
    for group, label in [(f"link{n}", f"link {n}, this run's controller") for n in links] + [("thesis", "thesis controller on (4.11)")]:
        for what, filtered in (("analysis", "no"), ("analysis-filter", "10 rad/s")):
            artifact = case.artifact(group, what)
            if artifact is None:
                continue
            s = analysis_summary(artifact)
            bands = ", ".join(f"{lo:.3g}-{hi:.3g}" for lo, hi in s["violations"]) or "none"
            rows.append((label, filtered, f"{s['peak']:.4f}", f"{s['frequency']:.3g}", f"{s['mu']:.4f}",
                         f"{s['agreement']:.1e}", bands))
    if rows:
        blocks.append(Table("Robust performance peaks (thesis: 0.6312 without, 1.0781 with the filter)",
                            ("controller", "filter", "peak", "at rad/s", "mu(M1) peak", "|difference|",
                             "bands > 1 (rad/s)"), tuple(rows), key="rp-peaks"))
    for what, fig in (("analysis", "5.18"), ("analysis-filter", "5.19")):
        curves = {}
        for group, label in [(f"link{n}", f"link {n}, this run") for n in links] + [("thesis", "thesis controller")]:
            artifact = case.artifact(group, what)
            if artifact is not None:
                curves[f"{label}: |W1 S| + |W2 T|"] = artifact.arrays["direct"]
                omega = artifact.arrays["omega"]
        if curves:
            caption = ("Robust performance against frequency" + (" with the 10 rad/s filter" if "filter" in what else "")
                       + f" (cf. thesis fig. {fig})")
            blocks.append(Figure(caption, magnitude_figure(omega, curves, ylabel="|W1 S| + |W2 T|", bound=1.0),
                                 key=f"fig-rp-{what}"))
    return Section("Robust performance", tuple(blocks), key="robust-performance")
