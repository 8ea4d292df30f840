"""Where a case's artifacts live, and reading them back.

``ilc run`` writes a case directory with this layout (one directory per pipeline stage); the
report reads it, and reads nothing else (it never recomputes results):

    out/<case>/
      config.json                       the merged configuration of the run
      pipeline.json                     what ran, cached or not, and how long each stage took
      link<n>/identify/plant.json       sysid: order table, G, validation outputs
      link<n>/reduce/nominal.json       BSPA nominal model, Bode data (figs. 4.6-4.9)
      link<n>/design/controller.json    D-K design, full and reduced controller, history
      link<n>/analyze/analysis.json, analysis-filter.json     |W1 S| + |W2 T|, mu (5.18, 5.19)
      link<n>/export/                   discrete controller: JSON, .mat, C
      thesis/analyze/analysis.json, analysis-filter.json      the thesis controller on (4.11)
      link<n>/simulate/trials-<variant>.json                  robust ILC trials (5.5-5.17)
      arm/adaptive/adaptive-<variant>.json                    adaptive ILC (6.3-6.7)
      report.html, report.pdf
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ilcbase.artifacts import Artifact, read_artifact

__all__ = ["Case", "TRIAL_VARIANTS", "ADAPTIVE_VARIANTS", "stage_dir"]

# name -> (W1 or setting, caption) of the robust ILC runs the report shows, in thesis order
TRIAL_VARIANTS = {
    "thesis": "W1 = 1/(0.09 s + 1)",
    "unity": "W1 = 1",
    "high": "W1 = 4/(0.1 s + 1)",
    "filter": "W1 = 1/(0.09 s + 1) with the 10 rad/s implementation filter",
    "truth": "W1 = 1/(0.09 s + 1) on the rig's true plant (4.4)/(4.5) instead of (1 + Delta W2) Gn",
}
ADAPTIVE_VARIANTS = {
    "sgn": "eta = [x, sgn(x)], exact velocities",
    "filtered": "numeric differentiation through the 6 and 4 rad/s low-pass filters",
    "sat": "sat instead of sgn, with measurement noise",
    "sgn-noise": "sgn with the same measurement noise",
}


def stage_dir(case: Path, group: str, stage: str) -> Path:
    """Directory of one stage, e.g. ``stage_dir(case, "link2", "design")``."""
    return Path(case) / group / stage


_FILES = {
    "plant": ("identify", "plant.json", "plant"),
    "nominal": ("reduce", "nominal.json", "nominal"),
    "controller": ("design", "controller.json", "controller"),
    "analysis": ("analyze", "analysis.json", "analysis"),
    "analysis-filter": ("analyze", "analysis-filter.json", "analysis"),
    "export": ("export", "export.json", None),
}


@dataclass(frozen=True)
class Case:
    """The artifacts of one case directory, read on demand; absent stages give None."""

    root: Path

    def artifact(self, group: str, what: str) -> Artifact | None:
        stage, name, kind = _FILES[what]
        return self._read(stage_dir(self.root, group, stage) / name, kind)

    def trials(self, group: str, variant: str) -> Artifact | None:
        return self._read(stage_dir(self.root, group, "simulate") / f"trials-{variant}.json", "trials")

    def adaptive(self, variant: str) -> Artifact | None:
        return self._read(stage_dir(self.root, "arm", "adaptive") / f"adaptive-{variant}.json", "adaptive")

    def document(self, name: str) -> Artifact | None:
        """A top-level artifact of the run: ``config`` or ``pipeline``."""
        return self._read(self.root / f"{name}.json", None)

    def links(self) -> list[int]:
        """Links that have an identification (or, failing that, a design) in this case."""
        found = sorted(int(p.name[4:]) for p in self.root.glob("link*") if p.name[4:].isdigit())
        return found

    @staticmethod
    def _read(path: Path, kind) -> Artifact | None:
        return read_artifact(path, kind) if path.is_file() else None
