import json
import os
import time

import numpy as np
import pytest

from ilcbase.artifacts import read_artifact, write_artifact
from ilccli.pipeline import Stage, run_pipeline


def _writer(calls, name):
    def action(ctx):
        calls.append(name)
        upstream = {k: v["out"].read_text() for k, v in ctx.upstream.items()}
        path = ctx.directory / "out.json"
        write_artifact(path, "test", {"config": dict(ctx.config), "upstream": upstream})
        return {"out": path}
    return action


def _stages(calls, weight=1.0, fail_at=None):
    def failing(ctx):
        raise KeyboardInterrupt
    return [
        Stage("identify", _writer(calls, "identify"), config={"orders": "3:15"}),
        Stage("design", failing if fail_at == "design" else _writer(calls, "design"),
              needs=("identify",), config={"w1": weight}),
        Stage("simulate", _writer(calls, "simulate"), needs=("design",), config={"delta": 0.5}),
    ]


def test_second_run_is_all_cached_and_says_so(tmp_path):
    calls, lines = [], []
    runs = run_pipeline(_stages(calls), tmp_path, fingerprint="x", announce=lines.append)
    assert [r.status for r in runs] == ["ran"] * 3
    calls.clear(), lines.clear()
    runs = run_pipeline(_stages(calls), tmp_path, fingerprint="x", announce=lines.append)
    assert calls == [] and [r.status for r in runs] == ["cached"] * 3
    assert all("up to date, not rerun" in line for line in lines)


def test_changed_weight_reruns_design_and_after_not_identification(tmp_path):
    calls = []
    run_pipeline(_stages(calls), tmp_path, fingerprint="x", announce=lambda s: None)
    calls.clear()
    run_pipeline(_stages(calls, weight=4.0), tmp_path, fingerprint="x", announce=lambda s: None)
    assert calls == ["design", "simulate"]


def test_changed_code_or_tampered_output_reruns(tmp_path):
    calls = []
    run_pipeline(_stages(calls), tmp_path, fingerprint="x", announce=lambda s: None)
    calls.clear()
    run_pipeline(_stages(calls), tmp_path, fingerprint="y", announce=lambda s: None)
    assert calls == ["identify", "design", "simulate"]
    calls.clear()
    (tmp_path / "design" / "out.json").write_text("{}")
    run_pipeline(_stages(calls), tmp_path, fingerprint="y", announce=lambda s: None)
    # design is redone from the same inputs; simulate's key depends on design's key, not on
    # the bytes of its file, so it stays valid
    assert calls == ["design"]


def test_interrupted_stage_keeps_earlier_artifacts_and_resumes(tmp_path):
    calls = []
    with pytest.raises(KeyboardInterrupt):
        run_pipeline(_stages(calls, fail_at="design"), tmp_path, fingerprint="x", announce=lambda s: None)
    assert calls == ["identify"]
    assert json.loads((tmp_path / "identify" / "out.json").read_text())["kind"] == "test"
    assert not (tmp_path / "design" / ".stamp.json").exists()
    assert not list(tmp_path.rglob("*.tmp"))
    calls.clear()
    runs = run_pipeline(_stages(calls), tmp_path, fingerprint="x", announce=lambda s: None)
    assert calls == ["design", "simulate"]
    assert [r.status for r in runs] == ["cached", "ran", "ran"]


def test_code_fingerprint_is_stable_within_a_process():
    from ilccli.pipeline import code_fingerprint
    assert code_fingerprint() == code_fingerprint()


def test_outputs_beside_the_stage_directory_are_cached_too(tmp_path):
    calls = []

    def report(ctx):
        calls.append("report")
        path = ctx.directory.parent / "report.html"
        path.write_text("<html></html>")
        return {"html": path}

    stages = [Stage("report", report, config={"k": 1})]
    run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)
    runs = run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)
    assert calls == ["report"] and runs[0].status == "cached"
    assert runs[0].outputs["html"].resolve() == (tmp_path / "report.html").resolve()


def _array_writer(calls):
    def action(ctx):
        calls.append(ctx.name)
        path = ctx.directory / "out.json"
        write_artifact(path, "test", {}, arrays={"x": np.arange(100.0)})
        return {"out": path}
    return action


def test_a_flipped_byte_in_a_cached_npz_reruns_the_stage(tmp_path):
    # issue 12: the stamp hashed only the JSON, so a damaged .npz passed as up to date
    calls = []
    stages = [Stage("a", _array_writer(calls))]
    run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)
    npz = tmp_path / "a" / "out.npz"
    data = bytearray(npz.read_bytes())
    data[-10] ^= 0x01
    npz.write_bytes(bytes(data))
    runs = run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)
    assert calls == ["a", "a"] and runs[0].status == "ran"
    assert read_artifact(tmp_path / "a" / "out.json").array("x")[-1] == 99.0


def test_a_case_directory_in_use_is_refused_and_stale_temporaries_are_removed(tmp_path):
    import subprocess
    import sys

    import ilcbase
    from ilcbase.errors import LockError

    stale = tmp_path / "a" / ".out.json.zz99zz99.tmp"     # left by a writer killed mid-write
    stale.parent.mkdir()
    stale.write_bytes(b"\0" * 1000)
    old = time.time() - 60
    os.utime(stale, (old, old))
    # another process holds the case directory (it loads ilcbase.locks without the package's
    # heavy __init__, to start fast)
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time, types; p = types.ModuleType('ilcbase'); p.__path__ = [sys.argv[2]]; "
        "sys.modules['ilcbase'] = p; from ilcbase.locks import case_lock\n"
        "with case_lock(sys.argv[1]):\n    print('locked', flush=True); time.sleep(60)"),
        str(tmp_path), os.path.dirname(ilcbase.__file__)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        calls = []
        with pytest.raises(LockError, match=f"in use by pid {holder.pid}"):
            run_pipeline([Stage("a", _array_writer(calls))], tmp_path, fingerprint="x", announce=lambda s: None)
        assert calls == [] and stale.exists()
    finally:
        holder.kill()
        holder.wait()
    run_pipeline([Stage("a", _array_writer(calls))], tmp_path, fingerprint="x", announce=lambda s: None)
    assert calls == ["a"] and not stale.exists()


def test_a_settled_output_is_checked_by_its_identity_and_a_write_still_reruns(tmp_path, monkeypatch):
    import ilccli.pipeline as pipeline

    calls = []
    stages = [Stage("a", _array_writer(calls))]
    run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)
    stamp = tmp_path / "a" / ".stamp.json"
    assert all("identity" not in e for e in json.loads(stamp.read_text())["outputs"].values())
    # as if the check came seconds after the write: times set back (the change time cannot be,
    # so the settling rule is relaxed), so the write below moves the modification time on any
    # file system clock, however coarse
    old = time.time() - 10
    for path in (tmp_path / "a").glob("out.*"):
        os.utime(path, (old, old))
    monkeypatch.setattr(pipeline, "_SETTLED", 0.0)
    run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)   # hashes, learns identities
    entry = json.loads(stamp.read_text())["outputs"]["out"]
    assert entry["identity"] and entry["companions"][0]["identity"]
    hashed = []
    monkeypatch.setattr(pipeline, "sha256_file", lambda p: hashed.append(p) or "")
    runs = run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)
    assert runs[0].status == "cached" and hashed == []   # nothing read again
    monkeypatch.undo()
    npz = tmp_path / "a" / "out.npz"
    data = bytearray(npz.read_bytes())
    data[-10] ^= 0x01
    npz.write_bytes(bytes(data))   # same size; its change time moves
    runs = run_pipeline(stages, tmp_path, fingerprint="x", announce=lambda s: None)
    assert calls == ["a", "a"] and runs[0].status == "ran"
