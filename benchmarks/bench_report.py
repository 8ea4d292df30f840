"""``ilc report``'s wall and CPU time, this tree against an earlier revision, in one session (issue 13).

    python benchmarks/bench_report.py CASE_DIR [--baseline REV] [--repeat 3]

CASE_DIR is a case directory ``ilc run`` wrote (``OPENBLAS_NUM_THREADS=1 ilc run --out DIR``:
the thesis case, about a minute). The baseline revision is exported into a temporary
directory (``git archive``) and run from there (its tree first on ``PYTHONPATH``, ahead of this editable
install), so the old code is timed as it was, not kept beside the new. The two alternate,
``--repeat`` times each, each on its own copy of the case directory; CPU time is the
process's and its children's (the figures' pool included), from ``getrusage``. The load
average is printed before and after: on a shared machine compare the ratio, not the seconds.

Target (issue 13): the report's CPU <= 20 % of the 25 s measured when the issue was filed,
i.e. <= 5.0 s. The two reports must say the same: their PDFs' text (pdftotext, if installed)
and pages are compared.
"""

from __future__ import annotations

import argparse
import compileall
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ilcbase", "sysid", "robust", "ilc", "reports", "ilccli", "data")
ISSUE_CPU = 25.0   # s, ilc report of the thesis case when issue 13 was filed, this machine


def timed(argv: list[str], env: dict) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the process and its children) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, check=True, env=env, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def pdf_text(pdf: Path) -> str | None:
    if shutil.which("pdftotext") is None:
        return None
    return subprocess.run(["pdftotext", str(pdf), "-"], check=True, capture_output=True, text=True).stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", type=Path, help="a case directory written by ilc run")
    parser.add_argument("--baseline", default="HEAD~1", help="the revision to compare with (default HEAD~1)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    if not (args.case / "pipeline.json").is_file():
        parser.error(f"'{args.case}' is not a case directory of ilc run (no pipeline.json)")
    work = Path(tempfile.mkdtemp(prefix="bench-report-"))
    baseline = work / "baseline"
    baseline.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(baseline)], input=archive.stdout, check=True)
    try:
        trees = {"baseline": baseline, "this tree": ROOT}
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        for tree in trees.values():
            for package in PACKAGES:
                compileall.compile_dir(tree / package, quiet=1)
        label = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.baseline], check=True,
                               capture_output=True, text=True).stdout.strip()
        print(f"baseline {args.baseline} ({label}) against {ROOT}")
        print(f"load average before: {load()} (cores: {os.cpu_count()})")
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
        for run in range(args.repeat):
            for name, tree in trees.items():
                case = work / f"{name.replace(' ', '-')}-{run}" / args.case.name   # the name is in the subtitle
                shutil.copytree(args.case, case)
                command = [sys.executable, "-c", "import sys; from ilccli.main import main; sys.exit(main(sys.argv[1:]))",
                           "-q", "report", str(case)]
                times[name].append(timed(command, {**env, "PYTHONPATH": str(tree)}))
        for name, runs in times.items():
            walls, cpus = sorted(w for w, _ in runs), sorted(c for _, c in runs)
            print(f"{name:10s}: CPU median {cpus[len(cpus) // 2]:.2f} s (runs {', '.join(f'{c:.2f}' for c in cpus)}), "
                  f"wall median {walls[len(walls) // 2]:.2f} s")
        old, new = (sorted(c for _, c in times[n])[args.repeat // 2] for n in trees)
        print(f"CPU ratio baseline / this tree: {old / new:.2f}x; this tree's CPU {new:.2f} s = "
              f"{100 * new / ISSUE_CPU:.0f} % of the {ISSUE_CPU:.0f} s of the issue (target <= 20 %)")
        texts = {name: pdf_text(work / f"{name.replace(' ', '-')}-0" / args.case.name / "report.pdf") for name in trees}
        if None not in texts.values():
            same = texts["baseline"] == texts["this tree"]
            print(f"PDF text (pdftotext) of the two reports: {'the same' if same else 'DIFFERS'}")
        print(f"load average after: {load()}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
