import pytest

from ilcbase.errors import ConfigError
from ilccli.configuration import default_config, default_text, load_config, merge_config

DEFAULTS = {"case": {"name": "thesis"}, "design": {"w1": "1/(0.09s+1)", "iterations": 6,
            "tolerance": 0.01, "variants": ["1"], "require_rp": False}}


def test_defaults_parse_and_are_commented():
    assert default_config()["case"]["name"] == "case"
    assert default_text().lstrip().startswith("#")


def test_without_a_file_the_bundled_thesis_case_with_both_links():
    config = load_config()
    assert config["case"]["name"] == "thesis" and config["case"]["compare_with_thesis"]
    assert list(config["links"]) == ["link1", "link2"]
    assert config["links"]["link2"]["estimation"].endswith("link2-square.csv")
    assert "simulate" in config["links"]["link2"]["stages"] and "simulate" not in config["links"]["link1"]["stages"]
    assert config["links"]["link2"]["dt"] == 0.004   # from the record's sidecar
    assert load_config("thesis") == config


def test_every_default_key_is_documented_by_a_comment():
    import re

    text = default_text()
    for match in re.finditer(r"^(?!#)(\w+) = ", text, re.M):
        before = text[:match.start()].rstrip().splitlines()[-1]
        assert before.startswith("#") or re.match(r"^\w+ = ", before), match[1]


def test_paths_are_relative_to_the_file_and_link_tables_override_the_shared_ones(tmp_path):
    (tmp_path / "r").mkdir()
    for name in ("e.csv", "v.csv"):
        (tmp_path / "r" / name).write_text("t,r,u,y\n0,0,0,0\n0.01,0,0,0\n")
    (tmp_path / "c.toml").write_text('[links.wrist]\nestimation = "r/e.csv"\nvalidation = "r/v.csv"\n'
                                     'controller = "1,0.1,30"\n[links.wrist.design]\nw1 = "unity"\n[design]\nw2 = "2"\n')
    config = load_config(tmp_path / "c.toml")
    arm = config["links"]["wrist"]
    assert arm["estimation"] == str(tmp_path / "r" / "e.csv") and arm["dt"] == 0.01
    assert arm["design"]["w1"] == "unity" and arm["design"]["w2"] == "2"   # own, then shared


def test_override_keeps_other_defaults():
    merged = merge_config(DEFAULTS, {"design": {"iterations": 9, "tolerance": 1}})
    assert merged["design"] == {"w1": "1/(0.09s+1)", "iterations": 9, "tolerance": 1.0,
                                "variants": ["1"], "require_rp": False}
    assert DEFAULTS["design"]["iterations"] == 6  # defaults untouched


def test_unknown_key_suggests_the_close_one():
    with pytest.raises(ConfigError, match=r"unknown key 'design.iteratons'; did you mean 'design.iterations'\?"):
        merge_config(DEFAULTS, {"design": {"iteratons": 3}})
    with pytest.raises(ConfigError, match=r"unknown key 'xyz'; known keys here: case, design"):
        merge_config(DEFAULTS, {"xyz": 1})


@pytest.mark.parametrize(
    "override, message",
    [
        ({"design": {"iterations": "six"}}, r"'design.iterations' = 'six'; expected an integer"),
        ({"design": {"require_rp": 1}}, r"'design.require_rp' = 1; expected true or false"),
        ({"design": {"variants": [1]}}, r"'design.variants' = \[1\]; expected a list of strings"),
        ({"design": 3}, r"'design' must be a table"),
    ],
)
def test_wrong_types_are_named(override, message):
    with pytest.raises(ConfigError, match=message):
        merge_config(DEFAULTS, override)


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match="missing.toml': file not found"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[case\nname = 1\n")
    with pytest.raises(ConfigError, match="bad.toml': not valid TOML"):
        load_config(bad)
    good = tmp_path / "good.toml"
    good.write_text('[case]\nname = "mine"\n[adaptive]\nenabled = true\n')
    assert load_config(good)["case"]["name"] == "mine"
