"""Hostile inputs and faults, as a new user or a full disk produces them (issue 12).

Each row of CASES is one case: what to run (``ilc`` arguments, or a call of the API), what
must come out (an exit code, or an exception type), a pattern of the message, and a text
the message must contain (the file, option or argument at fault). Every CLI case must print
exactly one line on stderr, and no case may change or add a file in its workspace (the
files and their hashes are compared before and after). A row may prepare the workspace
(``setup``) and inject an OS error (``fault``: the machine runs as root on tmpfs, where
permissions, read-only mounts and full disks cannot be made for real; the fault raises the
error the OS would). Add a row per new case.
"""

from __future__ import annotations

import errno
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from typing import Any, Callable

import control
import numpy as np
import pytest

import ilcbase
from ilcbase.artifacts import document_digest, read_artifact, write_artifact
from ilcbase.errors import ArtifactError, ConfigError, ModelError
from ilcbase.lti import as_statespace
from ilccli.main import main
from robust import balred, hinfsyn

from .conftest import snapshot


@dataclass(frozen=True)
class Case:
    id: str
    action: list | Callable[[], Any]   # ilc arguments (after -q), or a call of the API
    expect: int | type                 # exit code, or the exception type
    message: str                       # regular expression the message must match
    names: str                         # text the message must contain (the input at fault)
    setup: Callable | None = None      # setup(workspace) -> optional cleanup()
    fault: tuple | None = None         # (where, errno, file-name part) of an injected OS error


# ----- workspace preparations, one-liners in the table -------------------------------------------

def edit(name, change, reseal=False):
    """Change the JSON document ``name``; ``reseal``: recompute its integrity hash too (as a
    tool that rewrites artifacts would), so the check after the hash is reached."""
    def setup(work):
        path = work / name
        document = json.loads(path.read_text())
        change(document)
        if reseal:
            document["integrity"]["sha256"] = document_digest(document)
        path.write_text(json.dumps(document, indent=1))
    return setup


def text(name, content, encoding="utf-8"):
    def setup(work):
        (work / name).write_bytes(content.encode(encoding))
    return setup


def flip(name):
    def setup(work):
        data = bytearray((work / name).read_bytes())
        data[len(data) // 2] ^= 0x01
        (work / name).write_bytes(bytes(data))
    return setup


def remove(name):
    return lambda work: (work / name).unlink()


def model(name, num, den):
    """A hand-written model artifact (no integrity hash) with a transfer function."""
    record = {"form": "tf", "num": [[num]], "den": [[den]], "dt": 0.0}
    return text(name, json.dumps({"kind": "model", "schema": 1, "payload": {"system": record}}))


def held(directory):
    """Another process holds the case lock of ``directory`` (cleanup kills it)."""
    def setup(work):
        (work / directory).mkdir()
        proc = subprocess.Popen([sys.executable, "-c", (
            "import sys, time, types; p = types.ModuleType('ilcbase'); p.__path__ = [sys.argv[2]]; "
            "sys.modules['ilcbase'] = p; from ilcbase.locks import case_lock\n"
            "with case_lock(sys.argv[1]):\n    print('locked', flush=True); time.sleep(60)"),
            str(work / directory), os.path.dirname(ilcbase.__file__)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "locked"
        return lambda: (proc.kill(), proc.wait())
    return setup


def _times(factor):
    """Scale the first coefficient of the main system (B of a state-space one) by ``factor``."""
    def change(document):
        system = document["payload"]["system"]
        row = system["num"][0][0] if system["form"] == "tf" else system["B"][0]
        row[0] *= factor
    return change


GOOD_TF = ([1.0, 2.0], [1.0, 3.0, 2.0, 0.5])
NAN = float("nan")
P_SMALL = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 1.0], [1.0, 0.0]])
G_STABLE = control.tf([1.0, 2.0], [1.0, 3.0, 3.0, 1.0])
ANALYZE = ["analyze", "--plant", "nominal.json", "--controller", "controller.json", "--omega", "1e-2:1e3:50"]

CASES = [
    # --- ilc reduce: the input file ---------------------------------------------------------
    Case("reduce-missing-file", ["reduce", "nope.json"], 2, "file not found", "nope.json"),
    Case("reduce-input-is-a-directory", ["reduce", "sub"], 2, "not a file", "sub"),
    Case("reduce-non-utf8", ["reduce", "latin.json"], 2, "not UTF-8 text", "latin.json",
         setup=text("latin.json", '{"kind": "model", "payload": {"name": "Gr\u00fcn"}}', "latin-1")),
    Case("reduce-not-json", ["reduce", "bad.json"], 2, "not valid JSON", "bad.json", setup=text("bad.json", "{oops")),
    Case("reduce-json-list", ["reduce", "list.json"], 2, "not a toolkit artifact", "list.json",
         setup=text("list.json", "[1, 2, 3]")),
    Case("reduce-wrong-kind", ["reduce", "controller.json"], 2, "holds a 'controller'; expected", "controller.json"),
    Case("reduce-edited-payload", ["reduce", "nominal.json"], 2, "was modified after it was written", "nominal.json",
         setup=edit("nominal.json", _times(1.05))),
    Case("reduce-edited-provenance", ["reduce", "nominal.json"], 2, "was modified after it was written",
         "nominal.json", setup=edit("nominal.json", lambda d: d["provenance"].update(stage="forged"))),
    Case("reduce-flipped-npz-byte", ["reduce", "nominal.json"], 2, "was modified .*array file", "nominal.npz",
         setup=flip("nominal.npz")),
    Case("reduce-missing-npz", ["reduce", "nominal.json"], 2, "array file .* is missing", "nominal.npz",
         setup=remove("nominal.npz")),
    Case("reduce-arrays-path-escapes", ["reduce", "nominal.json"], 2, "not a file name beside the artifact", "../x",
         setup=edit("nominal.json", lambda d: d["arrays"].update(file="../x"), reseal=True)),
    Case("reduce-arrays-absolute-path", ["reduce", "nominal.json"], 2, "not a file name beside", "/etc/hostname",
         setup=edit("nominal.json", lambda d: d["arrays"].update(file="/etc/hostname"), reseal=True)),
    Case("reduce-nan-model", ["reduce", "nan.json"], 2, "non-finite value nan", "nan.json",
         setup=model("nan.json", [1.0, NAN], [1.0, 3.0, 2.0])),
    Case("reduce-overflowing-model", ["reduce", "big.json"], 2, "non-finite value inf", "big.json",
         setup=text("big.json", '{"kind": "model", "payload": {"system": {"form": "tf", "num": [[[1e400]]], '
                                '"den": [[[1.0, 2.0]]], "dt": 0.0}}}')),
    Case("reduce-improper-model", ["reduce", "improper.json"], 2, "is improper: .*degree 2 > denominator degree 1",
         "improper.json", setup=model("improper.json", [1.0, 2.0, 3.0], [1.0, 1.0])),
    Case("reduce-zero-denominator", ["reduce", "zero.json"], 2, "zero denominator", "zero.json",
         setup=model("zero.json", [1.0], [0.0, 0.0])),
    Case("reduce-no-system", ["reduce", "nosys.json"], 2, "no system under 'system'", "nosys.json",
         setup=text("nosys.json", '{"kind": "model", "payload": {"fit": 1}}')),
    Case("reduce-unknown-form", ["reduce", "zpk.json"], 2, "form 'tf' or 'ss'", "zpk.json",
         setup=text("zpk.json", '{"kind": "model", "payload": {"system": {"form": "zpk"}}}')),
    Case("reduce-integrator", ["reduce", "int.json"], 2, "on the imaginary axis", "int.json",
         setup=model("int.json", [1.0], [1.0, 1.0, 0.0])),
    Case("reduce-order-too-high", ["reduce", "model.json", "--order", "99"], 2, "'order' must be an integer from 0 to 5",
         "'order'"),
    Case("reduce-order-negative", ["reduce", "model.json", "--order", "-1"], 2, "got -1", "'order'"),
    Case("reduce-both-inputs", ["reduce", "model.json", "--bundled", "thesis-g2"], 2, "either PLANT.json or --bundled",
         "--bundled"),
    Case("reduce-no-input", ["reduce"], 2, "expected PLANT.json", "PLANT.json"),
    # --- ilc reduce: the output ------------------------------------------------------------
    Case("reduce-empty-output", ["reduce", "model.json", "-o", ""], 2, "expected a file name", "-o ''"),
    Case("reduce-output-is-a-directory", ["reduce", "model.json", "-o", "sub"], 2, "is a directory", "sub"),
    Case("reduce-output-is-cwd", ["reduce", "model.json", "-o", "."], 2, "is a directory", "'.'"),
    Case("reduce-output-under-a-file", ["reduce", "model.json", "-o", "notes.txt/n.json"], 2,
         "is a file, not a directory", "notes.txt"),
    # --- OS errors (injected: see the module docstring) -------------------------------------
    Case("reduce-input-eacces", ["reduce", "model.json"], 2, "Permission denied; check the permissions", "model.json",
         fault=("read", errno.EACCES, "model.json")),
    Case("reduce-input-eisdir", ["reduce", "model.json"], 2, "Is a directory", "model.json",
         fault=("read", errno.EISDIR, "model.json")),
    Case("reduce-output-erofs", ["reduce", "model.json", "-o", "n.json"], 2, "read-only", "n.npz",
         fault=("mkstemp", errno.EROFS, "")),
    Case("reduce-output-eperm", ["reduce", "model.json", "-o", "n.json"], 2, "not permitted", "n.npz",
         fault=("mkstemp", errno.EPERM, "")),
    Case("reduce-output-eacces", ["reduce", "model.json", "-o", "n.json"], 2, "Permission denied", "n.npz",
         fault=("mkstemp", errno.EACCES, "")),
    Case("reduce-disk-full", ["reduce", "model.json", "-o", "n.json"], 4, "No space left on device; the disk is full",
         "n.npz", fault=("fsync", errno.ENOSPC, "")),
    Case("reduce-disk-full-at-the-json-keeps-the-old-pair", ["reduce", "model.json", "-o", "nominal.json"], 4,
         "the disk is full", "nominal.json", fault=("fsync-second", errno.ENOSPC, "")),
    Case("reduce-quota", ["reduce", "model.json", "-o", "n.json"], 4, "quota", "n.npz", fault=("fsync", errno.EDQUOT, "")),
    # --- ilc analyze -----------------------------------------------------------------------
    Case("analyze-missing-plant", [*ANALYZE[:2], "nope.json", *ANALYZE[3:]], 2, "not found", "nope.json"),
    Case("analyze-edited-controller", ANALYZE, 2, "was modified after it was written", "controller.json",
         setup=edit("controller.json", _times(1.05))),
    Case("analyze-non-utf8-controller", ANALYZE, 2, "not UTF-8 text", "controller.json",
         setup=text("controller.json", "\u00ff\u00fe", "latin-1")),
    Case("analyze-plant-is-a-controller-kind", [*ANALYZE[:4], "nominal.json", *ANALYZE[5:]], 2,
         "holds a 'nominal'; expected 'controller' or 'model'", "nominal.json"),
    Case("analyze-nan-plant", [*ANALYZE[:2], "nan.json", *ANALYZE[3:]], 2, "non-finite value nan", "nan.json",
         setup=model("nan.json", [NAN], [1.0, 1.0])),
    Case("analyze-bad-omega", [*ANALYZE[:-1], "10:1:50"], 2, "--omega", "--omega"),
    Case("analyze-output-is-a-directory", [*ANALYZE, "-o", "sub"], 2, "is a directory", "sub"),
    Case("analyze-disk-full", [*ANALYZE, "-o", "a.json"], 4, "the disk is full", "a.npz",
         fault=("fsync", errno.ENOSPC, "")),
    # --- ilc run ---------------------------------------------------------------------------
    Case("run-non-utf8-config", ["run", "latin.toml", "--out", "case"], 2, "is not UTF-8 text", "latin.toml",
         setup=text("latin.toml", "[case]\nname = 'Gr\u00fcn'\n", "latin-1")),
    Case("run-missing-config", ["run", "nope.toml", "--out", "case"], 2, "file not found", "nope.toml"),
    Case("run-out-is-a-file", ["run", "--out", "notes.txt"], 2, "File exists; it exists and is not what is needed",
         "notes.txt"),
    Case("run-case-directory-in-use", ["run", "--out", "case"], 4, "is in use by pid .*--wait SECONDS", "case",
         setup=held("case")),
    Case("run-config-eacces", ["run", "c.toml", "--out", "case"], 2, "Permission denied", "c.toml",
         setup=text("c.toml", "[case]\nname = 'x'\n"), fault=("read", errno.EACCES, "c.toml")),
    # --- the API ---------------------------------------------------------------------------
    Case("balred-empty-omega", lambda: balred(G_STABLE, 2, omega=[]), ConfigError, "non-empty 1-D array", "'omega'"),
    Case("balred-nan-omega", lambda: balred(G_STABLE, 2, omega=[1.0, NAN]), ConfigError, "entry 1 is nan", "'omega'"),
    Case("balred-negative-omega", lambda: balred(G_STABLE, 2, omega=[-1.0, 1.0]), ConfigError, ">= 0", "'omega'"),
    Case("balred-2d-omega", lambda: balred(G_STABLE, 2, omega=np.ones((2, 2))), ConfigError, "1-D", "'omega'"),
    Case("balred-text-omega", lambda: balred(G_STABLE, 2, omega="fast"), ConfigError, "frequencies", "'omega'"),
    Case("balred-unknown-method", lambda: balred(G_STABLE, 2, "magic"), ConfigError, "unknown 'magic'", "'method'"),
    Case("balred-nan-model", lambda: balred(control.tf([1.0, NAN], [1.0, 2.0, 1.0]), 1), ModelError,
         "non-finite value nan", "'sys'"),
    Case("balred-not-a-system", lambda: balred([1, 2], 1), ModelError, "expected a python-control", "'sys'"),
    Case("statespace-improper", lambda: as_statespace(control.tf([1.0, 0.0, 0.0], [1.0, 1.0]), "T"), ModelError,
         "is improper", "'T'"),
    Case("statespace-inf", lambda: as_statespace(control.ss([[np.inf]], [[1.0]], [[1.0]], [[0.0]]), "G"), ModelError,
         "A has non-finite value inf", "'G'"),
    Case("hinfsyn-nmeas-zero", lambda: hinfsyn(P_SMALL, 0, 1), ConfigError, "positive integer", "'nmeas'"),
    Case("hinfsyn-nan-plant", lambda: hinfsyn(control.ss([[NAN]], [[1.0, 1.0]], [[1.0], [1.0]], [[0, 1], [1, 0]]), 1, 1),
         ModelError, "non-finite", "'P'"),
    Case("read-artifact-directory", lambda: read_artifact(pathlib.Path("sub")), ArtifactError, "not a file", "sub"),
    Case("write-artifact-onto-a-directory", lambda: write_artifact("sub", "x", {}), ArtifactError, "is a directory",
         "sub"),
    Case("read-artifact-edited", lambda: read_artifact("controller.json"), ArtifactError, "was modified",
         "controller.json", setup=edit("controller.json", lambda d: d["payload"].update(w1=None))),
]


def _inject(monkeypatch, fault):
    """Make the OS error of ``fault`` happen where the OS would raise it (OSError(errno, ...)
    is the errno's subclass, e.g. PermissionError)."""
    where, code, name = fault
    if where == "read":
        real = pathlib.Path.read_text

        def read_text(self, *args, **kwargs):
            if self.name == name:
                raise OSError(code, os.strerror(code), str(self))
            return real(self, *args, **kwargs)
        monkeypatch.setattr(pathlib.Path, "read_text", read_text)
    elif where == "mkstemp":
        def mkstemp(*args, dir=None, **kwargs):
            raise OSError(code, os.strerror(code), str(dir))
        monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    elif where in ("fsync", "fsync-second"):
        calls = []
        real = os.fsync

        def fsync(fd):     # a write that fails for lack of space: no file name, as the OS gives it
            calls.append(fd)
            if where == "fsync" or len(calls) == 2:
                raise OSError(code, os.strerror(code))
            real(fd)
        monkeypatch.setattr(os, "fsync", fsync)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_case(case, workspace, monkeypatch, capsys):
    cleanup = case.setup(workspace) if case.setup else None   # a callable, or None
    try:
        before = snapshot(workspace)
        if case.fault:
            _inject(monkeypatch, case.fault)
        if callable(case.action):
            with pytest.raises(case.expect, match=case.message) as info:
                case.action()
            message = str(info.value)
        else:
            code = main(["-q", *case.action])
            err = capsys.readouterr().err
            lines = err.strip().splitlines()
            assert code == case.expect, err
            assert len(lines) == 1, err      # one line: no traceback, no second message
            message = lines[0]
            assert message.startswith(f"ilc {case.action[0] if case.action else ''}")
            assert re.search(case.message, message), message
        assert case.names in message, message
        monkeypatch.undo()
        assert snapshot(workspace) == before  # nothing changed, nothing appeared, no temporary left
    finally:
        if cleanup:
            cleanup()


def test_the_table_is_large_and_ids_are_unique():
    assert len(CASES) >= 40 and len({c.id for c in CASES}) == len(CASES)
