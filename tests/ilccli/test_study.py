"""``ilc study``: points of a grid, a random sample or Monte Carlo chunks; the same table
serially, on a LocalCluster and on a separate `dask scheduler` + `dask worker` pair on the
loopback interface; a rerun evaluates only the missing points."""

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ilcbase.artifacts import read_artifact
from ilcbase.errors import ConfigError
from ilccli.main import main
from ilccli.study import PARAMETERS, _executor, evaluate_study, load_study, study_points

# The smallest design and trials that still give distinct rows: one D-K iteration, reduced
# orders up to 2, two trials of 1 s, a coarse check grid. The cluster tests take longest
# (each starts worker processes that import the toolkit and python-control).
SMALL = """
[study]
name = "small"
kind = "grid"
[parameters]
w1_tau = [0.05, 0.09]
w2_rinf = [1.5, 2.5]
[settings]
max_iterations = 1
max_order = 2
iterations = 2
duration = 1.0
check = [1e-3, 1e5, 40]
"""


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("study") / "small.toml"
    path.write_text(SMALL)
    return path


@pytest.fixture(scope="module")
def serial_out(study_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    assert main(["-q", "study", str(study_file), "--scheduler", "serial", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def serial(serial_out):
    return read_artifact(serial_out / "study.json", "study").payload


def test_the_study_writes_its_report_section(serial_out, serial):
    # The 2 x 2 grid over w1_tau x w2_rinf: both maps and the table of the four points, in HTML and PDF.
    html = (serial_out / "study.html").read_text()
    assert html.count("<svg") == 2 and 'id="study-mu"' in html and 'id="study-converged"' in html
    assert 'id="study-table"' in html
    for row in serial["table"]:
        assert f"{row['mu']:.4g}" in html
    assert (serial_out / "study.pdf").read_bytes().startswith(b"%PDF")


def test_grid_points_and_the_table(serial):
    assert [(r["w1_tau"], r["w2_rinf"]) for r in serial["table"]] == [(0.05, 1.5), (0.05, 2.5), (0.09, 1.5),
                                                                      (0.09, 2.5)]
    for row in serial["table"]:
        assert row["w2_tau"] == PARAMETERS["w2_tau"] and row["delta"] == PARAMETERS["delta"]
        assert 0 < row["mu"] < 2 and row["order"] >= 1 and row["rms"] > 0
    assert len({row["mu"] for row in serial["table"]}) == 4   # the weights change the design
    assert serial["summary"]["points"] == 4


def _same_table(a, b):
    """Equal rows: counts, flags and orders exactly; floats to 1e-9 relative (a design is a chain
    of factorizations whose last bits may depend on memory alignment in the process that ran it)."""
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for key in x:
            if isinstance(x[key], float):
                assert y[key] == pytest.approx(x[key], rel=1e-9), key
            else:
                assert x[key] == y[key], key


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_local_cluster_gives_the_serial_table(study_file, serial, tmp_path):
    assert main(["-q", "study", str(study_file), "--workers", "2", "--out", str(tmp_path), "--no-report"]) == 0
    assert not (tmp_path / "study.html").exists()
    _same_table(read_artifact(tmp_path / "study.json", "study").payload["table"], serial["table"])


def test_a_separate_scheduler_and_worker_give_the_serial_table(study_file, serial, tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                               "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:   # the scheduler's port is open
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.2)
        assert main(["-q", "study", str(study_file), "--scheduler", address, "--out", str(tmp_path), "--no-report"]) == 0
        _same_table(read_artifact(tmp_path / "study.json", "study").payload["table"], serial["table"])
    finally:
        for process in (worker, scheduler):
            process.terminate()
        for process in (worker, scheduler):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)


def test_a_rerun_evaluates_only_the_points_without_a_result(study_file, tmp_path, caplog):
    study = load_study(study_file)
    calls = []

    def fake(items):   # the bookkeeping is under test here, not the evaluation
        calls.extend(point for point, _, _ in items)
        return ((i, {"mu": point["w1_tau"] + point["w2_rinf"]}) for i, (point, _, _) in enumerate(items))

    first = evaluate_study(study, tmp_path, fake)
    assert len(calls) == 4 and [row["mu"] for row in first] == [1.55, 2.55, 1.59, 2.59]
    (tmp_path / "points" / "2.json").unlink()
    calls.clear()
    caplog.clear()
    caplog.set_level("INFO", logger="ilc.status")
    assert evaluate_study(study, tmp_path, fake) == first
    assert calls == [study_points(study)[2]]
    assert "study small: 3 of 4 points kept from an earlier run of the same study, 1 to evaluate" in caplog.text
    study["settings"] = {**study["settings"], "iterations": 3}   # other settings: every point again
    calls.clear()
    evaluate_study(study, tmp_path, fake)
    assert len(calls) == 4


def test_random_points_are_seeded_and_in_range(tmp_path):
    path = tmp_path / "r.toml"
    path.write_text('[study]\nkind = "random"\nsamples = 5\nseed = 3\n[parameters]\nw1_tau = [0.05, 0.2]\n'
                    'delta = [-1.0, 1.0]\n')
    points = study_points(load_study(path))
    assert points == study_points(load_study(path)) and len(points) == 5
    assert all(0.05 <= p["w1_tau"] <= 0.2 and -1 <= p["delta"] <= 1 for p in points)
    assert len({p["w1_tau"] for p in points}) == 5


def test_monte_carlo_chunks_cover_the_samples(tmp_path):
    path = tmp_path / "mc.toml"
    path.write_text('[study]\nkind = "monte_carlo"\nsamples = 600\nseed = 7\n[settings]\nchunk = 250\n')
    chunks = study_points(load_study(path))
    assert [(c["samples"], c["seed"]) for c in chunks] == [(250, 7), (250, 8), (100, 9)]


def test_a_small_monte_carlo_study_reports_the_converged_fraction(tmp_path, capsys):
    path = tmp_path / "mc.toml"
    path.write_text('[study]\nname = "mc"\nkind = "monte_carlo"\nsamples = 6\n'
                    '[settings]\nchunk = 3\niterations = 3\nduration = 2.0\nrtol = 0.5\n')
    assert main(["-q", "study", str(path), "--scheduler", "serial", "--out", str(tmp_path / "o")]) == 0
    payload = read_artifact(tmp_path / "o" / "study.json", "study").payload
    summary = payload["summary"]
    assert summary["samples"] == 6 and [r["samples"] for r in payload["table"]] == [3, 3]
    assert summary["fraction_converged"] == sum(r["converged"] for r in payload["table"]) / 6
    assert "Monte Carlo samples converged" in capsys.readouterr().out


@pytest.mark.parametrize("text, message", [
    ('[study]\nkind = "lattice"\n', "'study.kind' = 'lattice'; expected one of grid, random, monte_carlo"),
    ('[parameters]\nw3_tau = [1.0]\n', r"unknown parameter\(s\) \['w3_tau'\]"),
    ('[parameters]\ndelta = [0.5, 2.0]\n', r"'parameters.delta' = \[0.5, 2.0\]; expected values in \[-1, 1\]"),
    ('[study]\nkind = "random"\nsamples = 4\n[parameters]\nw1_tau = [0.2, 0.1]\n',
     "expected \\[low, high\\] with low <= high"),
    ('[parameters]\nw1_tau = [0.1]\n[settings]\niterations = 0\n', "'settings.iterations' = 0"),
    ('[parameters]\n', r"\[parameters\] is empty"),
])
def test_bad_studies_are_refused_naming_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_study(path)


def test_an_unknown_scheduler_is_refused():
    with pytest.raises(ConfigError, match="--scheduler 'mpi': expected local, serial or tcp://HOST:PORT"):
        _executor("mpi", None)


def test_a_monte_carlo_study_of_an_export_runs_the_exported_digital_loop(tmp_path, capsys):
    # The export's sections, learning law, plant and W2: the study's counts are those of
    # ilc.monte_carlo on the same systems and seeds (a Tustin export of a continuous design
    # draws in the continuous set, as `ilc simulate` does).
    import ilcdata
    from ilc import monte_carlo, sine_reference
    from ilcbase.artifacts import decode_system
    from robust import read_export, read_learning

    prefix = tmp_path / "thesis"
    assert main(["-q", "export", str(ilcdata.path("thesis-controller.json")), "--dt", "0.004", "--plant",
                 str(ilcdata.path("thesis-g2r.json")), "--w1", "thesis", "--w2", "tau=0.01,r0=0.5,rinf=2",
                 "--format", "json", "-o", str(prefix)]) == 0
    export = prefix.with_suffix(".json")
    path = tmp_path / "mc.toml"
    path.write_text(f'[study]\nname = "mcx"\nkind = "monte_carlo"\nsamples = 4\nseed = 5\n[settings]\n'
                    f'controller = "{export}"\nchunk = 2\niterations = 3\nduration = 1.0\nrtol = 0.5\n')
    assert main(["-q", "study", str(path), "--scheduler", "serial", "--out", str(tmp_path / "o"), "--no-report"]) == 0
    table = read_artifact(tmp_path / "o" / "study.json", "study").payload["table"]
    payload = read_artifact(export, "export").payload
    Gn, W2 = decode_system(payload["plant"], "plant"), decode_system(payload["w2"], "w2")
    _, yd = sine_reference(100.0, 0.1571, 1.0, 0.004)
    for row in table:
        direct = monte_carlo(Gn, read_export(export).implementation, read_learning(export), W2, yd, 0.004, 3,
                             samples=2, seed=row["seed"], rtol=0.5)
        assert row["converged"] == int(direct.converged.sum()) and row["stable"] == int(direct.stable.sum())
        assert row["worst_rms"] == pytest.approx(float(np.nanmax(direct.rms[:, -1])), rel=1e-12)
    path.write_text(path.read_text().replace("chunk = 2", "chunk = 2\ndt = 0.002"))
    capsys.readouterr()
    assert main(["-q", "study", str(path), "--scheduler", "serial", "--out", str(tmp_path / "o2"), "--no-report"]) == 2
    assert "'settings.dt' = 0.002: the export" in capsys.readouterr().err


IDENTIFY_ONLY = """
[case]
name = "small-case"
stages = ["identify"]

[links.link2]
estimation = "ilcdata:link2-square.csv"
validation = "ilcdata:link2-varying.csv"

[identify]
orders = "3:4"
"""


def test_ilc_report_adds_the_studies_named_by_study(serial_out, serial, tmp_path, capsys):
    # A case's report with one study: the study's section (maps and table) before the provenance.
    config = tmp_path / "case.toml"
    config.write_text(IDENTIFY_ONLY)
    case = tmp_path / "case"
    assert main(["-q", "run", str(config), "--out", str(case)]) == 0
    assert "study" not in (case / "report.html").read_text()
    assert main(["-q", "report", str(case), "--study", str(serial_out)]) == 0
    html = (case / "report.html").read_text()
    assert 'id="study-1-mu"' in html and 'id="study-1-converged"' in html and 'id="study-1-table"' in html
    for row in serial["table"]:
        assert f"{row['mu']:.4g}" in html
    index = read_artifact(case / "report.json", "report").payload
    anchors = [s["anchor"] for s in index["sections"]]
    assert anchors[-2:] == ["study-1", "provenance"]
    assert index["sections"][-2]["figures"] == ["study-1-mu", "study-1-converged"]


def test_ilc_report_refuses_a_study_directory_without_study_json(serial_out, tmp_path, capsys):
    config = tmp_path / "case.toml"
    config.write_text(IDENTIFY_ONLY)
    case = tmp_path / "case"
    assert main(["-q", "run", str(config), "--out", str(case)]) == 0
    before = (case / "report.html").read_bytes()
    capsys.readouterr()
    assert main(["-q", "report", str(case), "--study", str(tmp_path / "nothing-here")]) == 2
    err = capsys.readouterr().err
    assert "study '" in err and "nothing-here" in err and "no study.json there" in err
    assert (case / "report.html").read_bytes() == before   # the report is not touched
