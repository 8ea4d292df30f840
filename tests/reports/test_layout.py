"""The report's view of a case directory: only what the run configured, each artifact read once."""

import numpy as np

import reports.layout
from ilcbase.artifacts import write_artifact
from reports.layout import Case


def test_an_artifact_is_read_once_however_many_sections_ask(tmp_path, monkeypatch):
    write_artifact(tmp_path / "pipeline.json", "pipeline",
                   {"stages": [{"name": "link2/simulate", "outputs": ["thesis"]}]})
    (tmp_path / "link2" / "simulate").mkdir(parents=True)
    write_artifact(tmp_path / "link2" / "simulate" / "trials-thesis.json", "trials", {"n": 1},
                   arrays={"rms": np.arange(3.0)})
    reads = []
    original = reports.layout.read_artifact
    monkeypatch.setattr(reports.layout, "read_artifact", lambda *a, **k: reads.append(a[0]) or original(*a, **k))
    case = Case(tmp_path)
    first, second = case.trials("link2", "thesis"), case.trials("link2", "thesis")
    assert first is second and first.array("rms")[-1] == 2.0
    assert case.trials("link2", "unity") is None   # not configured: not read
    assert [p.name for p in reads] == ["pipeline.json", "trials-thesis.json"]
