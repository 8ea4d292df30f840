"""Fixtures of the hostile-case tests: a workspace of valid artifacts, made once per session
and copied for each case, and the snapshot that proves a failing command changed nothing."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest

import ilcdata
from ilcbase.artifacts import encode_system, write_artifact
from ilccli.main import main


@pytest.fixture(scope="session")
def template(tmp_path_factory) -> Path:
    """nominal.json (+ .npz) from `ilc reduce`, controller.json (a controller artifact with
    weights, integrity-hashed), model.json (a hand-written model without a hash), notes.txt."""
    root = tmp_path_factory.mktemp("reliability-template")
    assert main(["-q", "reduce", "--bundled", "thesis-g2", "-o", str(root / "nominal.json")]) == 0
    C = ilcdata.load_model("thesis-controller")
    W1, W2 = ilcdata.load_model("thesis-w1"), ilcdata.load_model("thesis-w2")
    write_artifact(root / "controller.json", "controller",
                   {"system": encode_system(C), "w1": encode_system(W1), "w2": encode_system(W2)})
    shutil.copy(ilcdata.path("thesis-g2.json"), root / "model.json")
    (root / "notes.txt").write_text("a file where a directory is expected\n")
    (root / "sub").mkdir()
    return root


@pytest.fixture
def workspace(template, tmp_path, monkeypatch) -> Path:
    work = tmp_path / "work"
    shutil.copytree(template, work)
    monkeypatch.chdir(work)
    return work


def snapshot(root: Path) -> dict[str, str]:
    """Every file under ``root`` (hidden ones included) with the SHA-256 of its bytes."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}
