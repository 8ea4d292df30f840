import json

import pytest

from ilccli.configuration import case_text, default_text
from ilccli.main import main


def test_dump_prints_the_shipped_defaults_and_the_thesis_case(capsys):
    assert main(["config", "--dump"]) == 0
    assert capsys.readouterr().out == default_text()
    assert main(["config", "--dump", "thesis"]) == 0
    assert capsys.readouterr().out == case_text("thesis")


def test_check_reports_unknown_key_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "my.toml"
    bad.write_text('[case]\nnmae = "x"\n')
    assert main(["config", "--check", str(bad)]) == 2
    assert "unknown key 'case.nmae'; did you mean 'case.name'?" in capsys.readouterr().err


# issue 12, item 6: each value refused with the key, the value and what is expected
@pytest.mark.parametrize("text, message", [
    ("[adaptive]\niterations = -5", r"'adaptive.iterations' = -5; expected an integer >= 1"),
    ("[export]\ndt = 0", r"'export.dt' = 0.0; expected a positive number"),
    ('[export]\nformats = "json,xml"', r"'export.formats' = 'json,xml'; expected comma-separated formats among json, mat, c"),
    ("[case]\nlinks = [3]", r"'case.links' = \[3\] is no longer a key; links are tables now: \[links.NAME\]"),
    ('[identify]\nroute = "other"', r"'identify.route' = 'other'; expected one of 'auto', 'discrete', 'thesis', 'direct', 'projection', 'two-stage'"),
    ("[simulate]\nseed = -1", r"'simulate.seed' = -1; expected an integer >= 0"),
    ('[case]\nname = "../../escape"', r"'case.name' = '../../escape'; expected a directory name inside out/"),
    ("[simulate]\ndelta = 2", r"'simulate.delta' = 2.0; expected a number in \[-1, 1\]"),
    ("[design]\nreduce_rtol = 1.5", r"'design.reduce_rtol' = 1.5; expected a number between 0 and 1"),
    ('[design]\nw1 = "1/(0.09s+"', r"'design.w1' = '1/\(0.09s\+'; expected a weight"),
    ('[design]\ncheck = "1:10:3"', r"'design.check' = '1:10:3'; expected LOW:HIGH:N"),
    ('[adaptive]\nvariants = ["sgn", "fast"]', r"'adaptive.variants' = \['sgn', 'fast'\]; expected some of 'sgn'"),
    ('[links.x]\nestimation = "nope.csv"\nvalidation = "nope.csv"', r"'links.x.estimation' = '.*nope.csv'; expected an existing file"),
    ('[links."a/b"]\nstages = ["design"]', r"'links.a/b' = 'a/b'; expected a link name"),
    ('[links.x]\nstages = ["reduce"]', r"'links.x.stages' = \['reduce'\]; expected 'identify' too: 'reduce' needs it"),
    ('[links.x.design]\nmax_iterations = 0', r"'links.x.design.max_iterations' = 0; expected an integer >= 1"),
    ('[links.x]\nsample = 1', r"unknown key 'links.x.sample'"),
    ('[simulate]\nreference = "yd.csv"', r"'simulate.reference' = '.*yd.csv'; expected \"\": `ilc simulate` cannot read"),
])
def test_check_refuses_values_out_of_range_or_choice(tmp_path, capsys, text, message):
    import re

    path = tmp_path / "bad.toml"
    path.write_text(text + "\n[adaptive]\nenabled = true\n" if "[adaptive]" not in text else text + "\nenabled = true\n")
    assert main(["config", "--check", str(path)]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert err.count("\n") == 1   # one line


def test_sizes_that_cannot_fit_in_memory_are_refused_before_any_work(tmp_path, capsys):
    path = tmp_path / "big.toml"
    path.write_text("[adaptive]\nenabled = true\niterations = 100000000\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "'adaptive.iterations' = 100000000; expected a run that fits in memory: it needs about" in err
    assert "GiB" in err and not (tmp_path / "out").exists()


def test_check_prints_the_checked_configuration_with_links_completed(tmp_path, capsys):
    assert main(["-q", "init", str(tmp_path), "--example", "--links", "base,elbow"]) == 0
    capsys.readouterr()
    assert main(["config", "--check", str(tmp_path / "ilc.toml")]) == 0
    config = json.loads(capsys.readouterr().out)
    assert list(config["links"]) == ["base", "elbow"]
    elbow = config["links"]["elbow"]
    assert elbow["estimation"] == str(tmp_path.resolve() / "records/elbow-estimation.csv")
    assert elbow["dt"] == 0.004 and elbow["design"]["w1"] == "1/(0.09s+1)" and elbow["stages"][0] == "identify"


def test_init_refuses_to_overwrite_and_bad_link_names(tmp_path, capsys):
    assert main(["init", str(tmp_path)]) == 0
    assert main(["init", str(tmp_path)]) == 2
    assert "exists; give --force" in capsys.readouterr().err
    assert main(["init", str(tmp_path / "x"), "--links", "base,../up"]) == 2
    assert "--links 'base,../up'" in capsys.readouterr().err
