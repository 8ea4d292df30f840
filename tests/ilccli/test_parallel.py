"""``ilc run --jobs``: independent stages in worker processes give the artifacts, the stamps
and the log of the sequential run, in pipeline order; failures and the cache behave as in
the sequential run (ilccli.parallel)."""

import json
import re
import shutil
from pathlib import Path

import pytest

from ilcbase.artifacts import read_artifact
from ilccli.main import main
from ilccli.parallel import run_stages
from ilccli.pipeline import Stage

CASE = Path(__file__).with_name("parallel_case.toml")
_RECORD = re.compile(r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d+ ")   # a log record, not a stage's output


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("parallel")
    for jobs in (1, 2):
        assert main(["-q", "run", str(CASE), "--out", str(root / f"jobs{jobs}"), "--jobs", str(jobs)]) == 0
    return root / "jobs1", root / "jobs2"


def _statuses(case_dir):
    return [(s["name"], s["status"]) for s in read_artifact(case_dir / "pipeline.json").payload["stages"]]


def _stage_output(case_dir):
    """What the stages printed to the log, in order, with the case directory made neutral."""
    lines = (case_dir / "log.txt").read_text().splitlines()
    return [line.replace(str(case_dir), "CASE") for line in lines if not _RECORD.match(line)]


def test_two_jobs_give_the_sequential_artifacts_and_log(runs):
    sequential, parallel = runs
    assert _statuses(parallel) == _statuses(sequential) == [
        (f"{link}/{stage}", "ran") for link in ("link1", "link2") for stage in ("identify", "reduce")]
    for stage, name in (("identify", "plant"), ("reduce", "nominal")):
        for link in ("link1", "link2"):
            a, b = (json.dumps(read_artifact(d / link / stage / f"{name}.json").payload).replace(str(d), "CASE")
                    for d in runs)
            assert a == b, f"{link}/{stage}"   # same computation, whichever process ran it
    output = _stage_output(parallel)
    assert output == _stage_output(sequential)
    commands = [line.split()[2] for line in output if line.startswith("$ ilc ")]
    assert commands == ["identify", "reduce", "identify", "reduce"]   # pipeline order: link1's chain first


def test_a_parallel_rerun_is_cached(runs, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(runs[1], copy)
    assert main(["-q", "run", str(CASE), "--out", str(copy), "--jobs", "2"]) == 0
    assert {status for _, status in _statuses(copy)} == {"cached"}


def _write(name):
    def action(context):
        path = context.directory / f"{name}.txt"
        path.write_text(name)
        return {"out": path}
    return action


def _fail(context):
    raise RuntimeError("stage b breaks")


def test_a_failing_stage_is_raised_after_the_others_and_its_dependants_do_not_start(tmp_path):
    stages = [Stage("a", _write("a")), Stage("b", _fail), Stage("c", _write("c"), needs=("b",)),
              Stage("d", _write("d"))]
    with pytest.raises(RuntimeError, match="stage b breaks"):   # three jobs: a, b and d start at once
        run_stages(stages, tmp_path, jobs=3, announce=lambda line: None)
    assert (tmp_path / "a" / ".stamp.json").is_file() and (tmp_path / "d" / ".stamp.json").is_file()
    assert not (tmp_path / "b" / ".stamp.json").exists() and not (tmp_path / "c").exists()
    # the rerun keeps a and d and runs b again
    stages[1] = Stage("b", _write("b"))
    lines = []
    runs = run_stages(stages, tmp_path, jobs=2, announce=lines.append)
    assert [r.status for r in runs] == ["cached", "ran", "ran", "cached"]
    assert [line.split(":")[0] for line in lines] == ["[1/4] a", "[2/4] b", "[3/4] c", "[4/4] d"]


def test_jobs_must_be_positive(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit:   # argparse's usage error
        main(["run", str(CASE), "--out", str(tmp_path / "x"), "--jobs", "0"])
    assert exit.value.code == 2
    assert "--jobs '0': expected a whole number >= 1" in capsys.readouterr().err


def test_the_longest_chain_is_started_first():
    from ilccli.parallel import _heights

    def nothing(context):
        return {}

    stages = [Stage("a/identify", nothing), Stage("a/design", nothing, needs=("a/identify",)),
              Stage("b/identify", nothing), Stage("b/design", nothing, needs=("b/identify",)),
              Stage("b/simulate", nothing, needs=("b/design",)), Stage("arm", nothing)]
    heights = _heights(stages)
    assert heights == {"a/identify": 2, "a/design": 1, "b/identify": 3, "b/design": 2, "b/simulate": 1, "arm": 1}
    # what the scheduler sorts by: b's chain first, then pipeline order among equals
    ready = sorted(stages, key=lambda s: -heights[s.name])
    assert [s.name for s in ready][:3] == ["b/identify", "a/identify", "b/design"]


def _wait_for(name):
    """A stage that ends only when the file ``name`` appears in the case directory's parent."""
    def action(context):
        import time

        flag = context.directory.parent / name
        deadline = time.monotonic() + 30
        while not flag.exists():
            assert time.monotonic() < deadline, f"{flag} never appeared"
            time.sleep(0.01)
        path = context.directory / "out.txt"
        path.write_text("done")
        return {"out": path}
    return action


def test_work_for_an_idle_core_runs_once_while_the_last_stage_runs(tmp_path):
    # a is quick, b waits for the flag that the idle work writes: the run ends only if that work
    # ran while b was still running (one of two workers free, nothing left to start), and once
    calls = []

    def idle():
        calls.append(1)
        (tmp_path / "go").write_text("")

    runs = run_stages([Stage("a", _write("a")), Stage("b", _wait_for("go"))], tmp_path, jobs=2,
                      announce=lambda line: None, when_idle=idle)
    assert [r.status for r in runs] == ["ran", "ran"] and calls == [1]


def test_idle_work_that_fails_does_not_fail_the_run(tmp_path, caplog):
    def broken():
        raise RuntimeError("preparation failed")

    runs = run_stages([Stage("a", _write("a")), Stage("b", _write("b"), needs=("a",))], tmp_path, jobs=2,
                      announce=lambda line: None, when_idle=broken)
    assert [r.status for r in runs] == ["ran", "ran"]
    assert "work while a core was idle failed" in caplog.text and "preparation failed" in caplog.text
