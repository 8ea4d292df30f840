"""The README and the docs/ pages, run top to bottom as a reader would.

Every fenced block of README.md and docs/*.md is executed in page order in one temporary
directory: shell blocks (no language, or ``sh``) by bash with ``set -e``, ``python`` blocks by
this interpreter; a ``text`` block after a command block is output the page promises, and each
of its lines must appear in what the commands printed (so a figure a page states is one its own
commands produce). Installing (``python -m pip install ...``) is what set up this interpreter,
and ``python -m pytest`` is this test: both are left out. The placeholders ``EST.csv`` and
``VAL.csv`` are records the test writes first (a virtual rig of `ilc init --example`).

The README's `ilc run` (the whole thesis case, the suite's longest piece) is run once per
session, in the background from the moment the shared directory is made, while the pages that
do not read its case directory run beside it; the README's test and the pages that read
``out/thesis`` (``docs/report.md``) wait for it and check its output as if it had run in line.
"""

import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# The README walks first for a reader; here it runs in the background (it is the whole thesis
# case), so the pages that do not need its out/thesis come first and run beside it.
BACKGROUND = "README.md"
PAGES = ("docs/identification.md", "docs/design.md", "docs/export.md", "docs/simulation.md",
         "docs/configuration.md", "docs/arm.md", "README.md", "docs/report.md", "docs/study.md")
# Pages that read the README run's case directory out/thesis.
AFTER_BACKGROUND = ("docs/report.md", "docs/study.md")
_BACKGROUND_TIMEOUT = 1800   # s; the thesis case takes a few minutes on a loaded 2-core machine
_FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def blocks(page: Path):
    """(language, text) of each fenced block of a page, in order."""
    return [(m[1], m[2]) for m in _FENCE.finditer(page.read_text(encoding="utf-8"))]


def _shell(text: str) -> str:
    lines = []
    for line in text.replace("\\\n", " ").splitlines():
        if "-m pytest" in line:
            continue
        lines.append(re.sub(r"python -m pip install [^&]*&&\s*", "", line))
    return "\n".join(lines)


def _normalize(text: str) -> str:
    return " ".join(text.split())


class _Walk(threading.Thread):
    """One page walked in a thread (its commands are subprocesses); the error, if any, kept for the test."""

    def __init__(self, page: str, cwd: Path):
        super().__init__(name=f"walk {page}", daemon=True)
        self.page, self.cwd, self.error = page, cwd, None

    def run(self):
        try:
            walk(self.page, self.cwd)
        except BaseException as exc:   # re-raised in the test's thread by result()
            self.error = exc

    def result(self):
        self.join(_BACKGROUND_TIMEOUT)
        assert not self.is_alive(), f"{self.page}: still running after {_BACKGROUND_TIMEOUT} s"
        if self.error is not None:
            raise self.error


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    work = tmp_path_factory.mktemp("walkthrough")
    env = _env()
    subprocess.run([sys.executable, "-m", "ilccli", "-q", "init", "rig", "--example"], cwd=work, env=env, check=True,
                   capture_output=True)
    for placeholder, record in (("EST", "link1-estimation"), ("VAL", "link1-validation")):
        for suffix in (".csv", ".json"):
            shutil.copy(work / "rig" / "records" / f"{record}{suffix}", work / f"{placeholder}{suffix}")
    background = _Walk(BACKGROUND, work)
    background.start()
    yield work, background
    background.join(_BACKGROUND_TIMEOUT)


def _env():
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


def _run(language, text, cwd):
    if language == "python":
        command = [sys.executable, "-c", text]
    else:
        command = ["bash", "-c", "set -euo pipefail\n" + _shell(text)]
    result = subprocess.run(command, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"{language or 'shell'} block failed:\n{text}\n--- stdout\n{result.stdout}\n" \
                                   f"--- stderr\n{result.stderr[-3000:]}"
    return result.stdout + result.stderr


def walk(page: str, cwd: Path) -> None:
    """Run a page's blocks in order; each ``text`` block's lines must be in the output before it."""
    output = ""
    for language, text in blocks(ROOT / page):
        if language == "text":
            said = _normalize(output)
            missing = [line for line in text.splitlines() if line.strip() and _normalize(line) not in said]
            assert not missing, f"{page}: promised output not printed: {missing}\n--- printed\n{output[-3000:]}"
        elif language in ("", "sh", "python"):
            output = _run(language, text, cwd)
            if os.environ.get("ILC_DOCS_DUMP"):
                print(f"===== {page}\n{text}\n----- output\n{output}")


@pytest.mark.parametrize("page", PAGES)
def test_page_runs_and_prints_what_it_states(page, workdir):
    work, background = workdir
    if page == BACKGROUND:
        background.result()
        return
    if page in AFTER_BACKGROUND:
        background.result()
    walk(page, work)


def test_pages_do_not_overwrite_each_others_outputs():
    """Every -o/--out/--output path of the pages is written by one page only (a page may run a
    command again on purpose: docs/study.md resumes its study)."""
    writers: dict[str, set[str]] = {}
    for page in PAGES:
        for language, text in blocks(ROOT / page):
            if language in ("", "sh"):
                for path in re.findall(r"(?:-o|--out|--output)\s+(\S+)", _shell(text)):
                    writers.setdefault(path, set()).add(page)
    shared = {path: sorted(pages) for path, pages in writers.items() if len(pages) > 1}
    assert not shared, shared
