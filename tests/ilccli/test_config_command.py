from ilccli.configuration import default_text
from ilccli.main import main


def test_dump_prints_the_shipped_defaults(capsys):
    assert main(["config", "--dump"]) == 0
    assert capsys.readouterr().out == default_text()


def test_check_reports_unknown_key_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "my.toml"
    bad.write_text('[case]\nnmae = "x"\n')
    assert main(["config", "--check", str(bad)]) == 2
    assert "unknown key 'case.nmae'; did you mean 'case.name'?" in capsys.readouterr().err
