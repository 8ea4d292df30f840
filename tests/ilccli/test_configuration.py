import pytest

from ilcbase.errors import ConfigError
from ilccli.configuration import default_config, default_text, load_config, merge_config

DEFAULTS = {"case": {"name": "thesis"}, "design": {"w1": "1/(0.09s+1)", "iterations": 6,
            "tolerance": 0.01, "variants": ["1"], "require_rp": False}}


def test_defaults_parse_and_are_commented():
    assert default_config()["case"]["name"] == "thesis"
    assert default_text().lstrip().startswith("#")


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
    good.write_text('[case]\nname = "mine"\n')
    assert load_config(good)["case"]["name"] == "mine"
