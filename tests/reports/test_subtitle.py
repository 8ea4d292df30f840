"""The report's subtitle names the stages the case configured, not the thesis path for every case."""

from pathlib import Path
from types import SimpleNamespace

from reports.build import _subtitle


def _case(config, thesis=False):
    return SimpleNamespace(config={"case": {"name": "c"}, "source": "c.toml", **config}, root=Path("out/c"),
                           thesis=thesis)


def test_arm_case_names_the_arm_and_no_reduction():
    text = _subtitle(_case({"links": {}, "arm": {"enabled": True, "designs": ["decentralized", "mimo"]}}))
    assert "2-DOF arm" in text and "decentralized and mimo design" in text
    assert "model reduction" not in text


def test_link_case_names_the_link_path_and_no_arm():
    text = _subtitle(_case({"links": {"link1": {}}, "arm": {"enabled": False}}))
    assert "model reduction" in text and "2-DOF arm" not in text


def test_the_subtitle_names_only_the_stages_the_links_ran():
    text = _subtitle(_case({"links": {"link2": {"stages": ["identify"]}}, "arm": {"enabled": False}}))
    assert "closed-loop identification" in text
    assert "model reduction" not in text and "mu-synthesis" not in text and "simulation" not in text
    text = _subtitle(_case({"links": {"a": {"stages": ["identify", "reduce"]}, "b": {"stages": ["design", "export"]}},
                            "arm": {"enabled": False}}))
    assert "closed-loop identification, model reduction, robust ILC design by mu-synthesis and export" in text
