"""The command line's error boundary (ilccli.main): exit codes, one line per failure, the
traceback only with --debug (or in a run's log file), and the BLAS thread limit."""

from __future__ import annotations

import errno
import re
import logging
import os
import subprocess
import sys
from importlib import metadata

import pytest

import ilccli.reduce
from ilcbase.errors import ConfigError
from ilccli.main import main
from ilccli.pipeline import Stage, run_pipeline


def _failing_with(exc):
    def run(args):
        raise exc
    return run


@pytest.mark.parametrize("exc, code, message", [
    (KeyboardInterrupt(), 130, r"^ilc reduce: interrupted; rerun to resume"),
    (ConfigError("'order': expected 3"), 2, r"^ilc reduce: error: 'order': expected 3$"),
    (OSError(errno.ENOSPC, "No space left on device", "out/p.json"), 4, r"'out/p.json': No space left .*disk is full"),
    (OSError(errno.EROFS, "Read-only file system", "out/p.json"), 2, r"'out/p.json': Read-only .*writable one"),
    (MemoryError(), 4, r"out of memory"),
    (RuntimeError("boom"), 1, r"internal error: RuntimeError: boom \(a bug; .*--debug\)"),
])
def test_each_failure_is_one_line_with_its_exit_code(monkeypatch, capsys, exc, code, message):
    monkeypatch.setattr(ilccli.reduce, "run", _failing_with(exc))
    assert main(["reduce", "x.json"]) == code
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and re.search(message, lines[0]), lines


def test_debug_prints_the_traceback_too(monkeypatch, capsys):
    monkeypatch.setattr(ilccli.reduce, "run", _failing_with(ConfigError("bad")))
    assert main(["--debug", "reduce", "x.json"]) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and err.strip().endswith("ilc reduce: error: bad")


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"ilc {metadata.version('ilc-toolkit')}"


def test_a_failing_stage_prints_one_line_and_its_traceback_goes_to_the_log(monkeypatch, capsys, tmp_path):
    # issue 12: every `ilc run` stage failure printed a full traceback before the message
    log = tmp_path / "log.txt"

    def run(args):
        handler = logging.FileHandler(log)
        logging.getLogger("ilc").addHandler(handler)
        try:
            def fail(ctx):
                raise ConfigError("'w1' has poles [11.1] outside the stability region")
            run_pipeline([Stage("link2/design", fail)], tmp_path / "case", fingerprint="x", announce=lambda s: None)
        finally:
            logging.getLogger("ilc").removeHandler(handler)
            handler.close()
    monkeypatch.setattr(ilccli.reduce, "run", run)
    assert main(["reduce", "x.json"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["ilc reduce: error: 'w1' has poles [11.1] outside the stability region"]
    text = log.read_text()
    assert "link2/design: failed" in text and "Traceback (most recent call last)" in text


def test_blas_threads_are_limited_before_numpy_is_loaded():
    # OpenBLAS reads OPENBLAS_NUM_THREADS when numpy loads it: the value must be set by then.
    # The child stops at numpy's import (no need to load the rest) and reports the value.
    code = (
        "import os, sys\n"
        "class Stop(Exception): pass\n"
        "class Finder:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'numpy':\n"
        "            print(os.environ.get('OPENBLAS_NUM_THREADS'), os.environ.get('OMP_NUM_THREADS')); raise Stop\n"
        "sys.meta_path.insert(0, Finder())\n"
        # ilccli.main itself may not load numpy (`ilc --help` does not): then the first stage does
        "try:\n    import ilccli.main\n    import numpy\nexcept Stop:\n    pass\n")
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["1", "1"], out.stderr
    env["OPENBLAS_NUM_THREADS"] = "2"   # an explicit setting wins
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["2", "1"], out.stderr
