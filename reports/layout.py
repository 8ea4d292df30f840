"""Where a case's artifacts live, what the run configured, and reading them back.

``ilc run`` writes a case directory with this layout (one directory per pipeline stage); the
report reads it, and reads nothing else (it never recomputes results):

    out/<case>/
      config.json                       the loaded configuration of the run (links, records, settings)
      pipeline.json                     the stages this run configured, cached or not, their outputs and times
      <link>/identify/plant.json        sysid: order table, G, validation outputs
      <link>/reduce/nominal.json        BSPA nominal model, Bode data (figs. 4.6-4.9)
      <link>/design/controller.json     D-K design, full and reduced controller, history
      <link>/analyze/analysis.json, analysis-filter.json     |W1 S| + |W2 T|, mu (5.18, 5.19)
      <link>/export/                    discrete controller: JSON, .mat, C
      <link>/simulate/trials-<variant>.json                  robust ILC trials (5.5-5.17)
      thesis/analyze/analysis.json, analysis-filter.json     the thesis controller on (4.11)
      thesis/reference/models.json      the thesis's printed models as frequency responses
      arm/adaptive/adaptive-<variant>.json                   adaptive ILC (6.3-6.7)
      arm/identify/plant.json           the arm's 2 x 2 plant (MIMO OE) and its coupling
      arm/linearize/linearization.json  the arm linearized at the circle's mid-point, beside the identified plant
      arm/design/controller.json        the decentralized design (one design per joint)
      arm/export/export.json, export-joint<i>.*              coupled-loop checks, one export per joint
      arm/simulate/trials.json, arm/study/study.json         robust ILC on the nonlinear arm, random arms
      arm/mimo-design/, arm/mimo-export/, arm/mimo-simulate/ the same for the MIMO design (mu-synthesis)
      report/                           the report stage's stamp
      report.html, report.pdf, report.json

A file is read only when ``pipeline.json`` lists its stage and output: artifacts that an
earlier run left behind, of stages this run did not configure, are not part of its report.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from ilcbase.artifacts import Artifact, read_artifact
from ilcbase.errors import ArtifactError

__all__ = ["Case", "ADAPTIVE_VARIANTS", "stage_dir"]

ADAPTIVE_VARIANTS = {
    "sgn": "eta = [x, sgn(x)], exact velocities",
    "filtered": "numeric differentiation through the 6 and 4 rad/s low-pass filters",
    "sat": "sat instead of sgn, with measurement noise",
    "sgn-noise": "sgn with the same measurement noise",
}

# artifact name -> (stage, output name in pipeline.json, file, kind)
_FILES = {
    "plant": ("identify", "plant", "plant.json", "plant"),
    "nominal": ("reduce", "nominal", "nominal.json", "nominal"),
    "controller": ("design", "controller", "controller.json", "controller"),
    "analysis": ("analyze", "analysis", "analysis.json", "analysis"),
    "analysis-filter": ("analyze", "analysis-filter", "analysis-filter.json", "analysis"),
    "export": ("export", "export", "export.json", None),
    "reference": ("reference", "models", "models.json", "reference"),
    "linearization": ("linearize", "linearization", "linearization.json", "model"),
    "arm-trials": ("simulate", "trials", "trials.json", "trials"),
    "mimo-controller": ("mimo-design", "controller", "controller.json", "controller"),
    "mimo-export": ("mimo-export", "export", "export.json", None),
    "mimo-trials": ("mimo-simulate", "trials", "trials.json", "trials"),
    "arm-study": ("study", "study", "study.json", "trials"),
}


def stage_dir(case: Path, group: str, stage: str) -> Path:
    """Directory of one stage, e.g. ``stage_dir(case, "link2", "design")``."""
    return Path(case) / group / stage


@dataclass(frozen=True)
class Case:
    """The configured run of one case directory; artifacts are read on demand, None when not configured."""

    root: Path

    @cached_property
    def config(self) -> dict[str, Any]:
        document = self.document("config")
        if document is None:
            raise ArtifactError(f"report: '{self.root}' has no config.json; the report follows a run of `ilc run`")
        return document.payload

    @cached_property
    def outputs(self) -> dict[str, list[str]]:
        """Stage name -> the names of its outputs, for every stage this run configured."""
        pipeline = self.document("pipeline")
        if pipeline is None:
            raise ArtifactError(f"report: '{self.root}' has no pipeline.json; the report follows a run of `ilc run`")
        return {s["name"]: list(s.get("outputs", [])) for s in pipeline.payload["stages"]}

    @property
    def thesis(self) -> bool:
        """Whether the run is set beside the thesis's numbers (the bundled thesis case)."""
        return bool(self.config["case"].get("compare_with_thesis"))

    def links(self) -> list[str]:
        """The case's link names, in the order of the configuration."""
        return list(self.config["links"])

    def link(self, name: str) -> dict[str, Any]:
        return self.config["links"][name]

    def ran(self, group: str, stage: str) -> bool:
        """Whether this run configured the stage (it ran, or was up to date)."""
        return f"{group}/{stage}" in self.outputs

    def linked(self, stage: str) -> list[str]:
        """The links whose ``stage`` this run configured."""
        return [name for name in self.links() if self.ran(name, stage)]

    def artifact(self, group: str, what: str) -> Artifact | None:
        stage, output, name, kind = _FILES[what]
        return self._output(group, stage, output, name, kind)

    def variants(self, group: str) -> list[str]:
        """The robust ILC runs of a link's simulate stage, in the configured order."""
        return list(self.outputs.get(f"{group}/simulate", []))

    def trials(self, group: str, variant: str) -> Artifact | None:
        return self._output(group, "simulate", variant, f"trials-{variant}.json", "trials")

    def adaptive(self, variant: str) -> Artifact | None:
        return self._output("arm", "adaptive", variant, f"adaptive-{variant}.json", "adaptive")

    def document(self, name: str) -> Artifact | None:
        """A top-level artifact of the run: ``config`` or ``pipeline``."""
        path = self.root / f"{name}.json"
        return read_artifact(path) if path.is_file() else None

    def _output(self, group, stage, output, name, kind) -> Artifact | None:
        if output not in self.outputs.get(f"{group}/{stage}", ()):
            return None
        path = stage_dir(self.root, group, stage) / name
        if (path, kind) not in self._read:   # sections share artifacts (a trial: its section, the comparison)
            self._read[path, kind] = read_artifact(path, kind) if path.is_file() else None
        return self._read[path, kind]

    @cached_property
    def _read(self) -> dict[tuple[Path, str], Artifact | None]:
        """Artifacts read so far: each is read (and its hashes checked) once per report."""
        return {}
