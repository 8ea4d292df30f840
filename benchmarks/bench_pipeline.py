"""The whole pipeline's wall and CPU time: ``ilc run --jobs 2`` against ``--jobs 1``, a cached rerun,
``ilc --help`` (issue 13).

    python benchmarks/bench_pipeline.py [--case thesis] [--jobs 2] [--keep DIR] [--baseline PYTHON]

Each run is a fresh process on a fresh case directory, both in the same session, so the ratio
sees the same machine; CPU time is the children's (user + system, workers included) from
``getrusage``. The toolkit's bytecode is compiled first (a pip install does the same; this
environment may set PYTHONDONTWRITEBYTECODE, which would make every start compile ~100
modules). The machine's load is printed before and after: on a shared machine the
``--jobs`` ratio is bounded by the cores the other processes leave free.

Targets (issue 13): ``--jobs 2`` >= 1.5x ``--jobs 1`` on wall time; first run's CPU <= 40 % of
the run's when the issue was filed (79 s on the machine of that day); the report's CPU <= 20 % of
its CPU then (34 s); cached rerun < 1 s wall; ``ilc --help`` < 0.5 s wall (quiet machine). The two
runs must produce the same artifacts (payloads compared with the case directory's name taken out).

The absolute figures of the issue were measured on another machine. ``--baseline PYTHON`` runs
the code of that day on this machine in the same session, so the ratios compare like with like:
PYTHON is an interpreter with that commit installed, e.g.

    git worktree add /tmp/ilc-d38f623 d38f623
    python -m venv /tmp/ilc-base && /tmp/ilc-base/bin/pip install /tmp/ilc-d38f623
    python benchmarks/bench_pipeline.py --baseline /tmp/ilc-base/bin/python

Its run is timed twice: with ``OPENBLAS_NUM_THREADS=1``, as its README told users to run it, and
without (how ``ilc run`` ran when the variable was not set); the ratios use the first, the lower.
"""

from __future__ import annotations

import argparse
import compileall
import json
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


def timed(argv: list[str], env: dict, cwd: Path | None = None) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the process and its children) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, check=True, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def payloads(case_dir: Path) -> dict[str, str]:
    """Every stage artifact's payload (JSON text, the directory's name removed, timings taken
    out: a D-K iteration records its seconds), by relative path."""
    found = {}
    for path in sorted(case_dir.glob("*/*/*.json")):
        payload = _untimed(json.loads(path.read_text()).get("payload"))
        found[str(path.relative_to(case_dir))] = json.dumps(payload).replace(str(case_dir), "CASE")
    return found


def _untimed(value):
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [_untimed(v) for v in value]
    return value


def stage_seconds(case_dir: Path) -> list[tuple[str, float]]:
    """Each stage's wall time as the run recorded it (pipeline.json; the report's from its log)."""
    stages = json.loads((case_dir / "pipeline.json").read_text())["payload"]["stages"]
    return [(s["name"], s.get("ran_seconds", s["seconds"])) for s in stages]


def _busy(_=None) -> float:
    """Wall seconds of a fixed CPU-bound task (a Python loop: no BLAS threads to oversubscribe)."""
    start = time.perf_counter()
    total = 0
    for i in range(5_000_000):
        total += i * i
    return time.perf_counter() - start


def core_ceiling(jobs: int, repeats: int = 3) -> float:
    """The wall ratio ``jobs`` processes can reach here: ``jobs`` copies of a CPU-bound task run at
    once against one alone. Virtual cores that share a physical core (or a host's frequency
    budget) run concurrent work slower than one alone, which bounds ``--jobs`` below ``jobs``x."""
    import multiprocessing

    alone = min(_busy() for _ in range(repeats))
    with multiprocessing.get_context("fork").Pool(jobs) as pool:
        together = min(max(pool.map(_busy, range(jobs))) for _ in range(repeats))
    return jobs * alone / together


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def baseline(python: Path, root: Path, case: str, env: dict) -> tuple[float, float]:
    """CPU seconds of the baseline's first run (with one BLAS thread) and of its report stage alone."""
    ilc = [str(python), "-m", "ilccli"]
    out = root / "baseline"
    # run outside the checkout (cwd=root): `python -m` puts the working directory first on
    # sys.path, where this tree's packages would shadow the baseline's
    cpus = {}
    for label, run_env in (("OPENBLAS_NUM_THREADS=1", env),
                           ("BLAS threads unset", {k: v for k, v in env.items() if k != "OPENBLAS_NUM_THREADS"})):
        shutil.rmtree(out, ignore_errors=True)
        # that day's ilc run knew the thesis case only, and took no case argument
        wall, cpus[label] = timed([*ilc, "-q", "run", "--out", str(out)], run_env, cwd=root)
        print(f"baseline ilc run {case} ({label}): {wall:.1f} s wall, {cpus[label]:.1f} s CPU (load now {load()})")
    wall, report = timed([*ilc, "-q", "report", str(out)], env, cwd=root)
    print(f"baseline ilc report: {wall:.1f} s wall, {report:.1f} s CPU")
    return cpus["OPENBLAS_NUM_THREADS=1"], report


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="thesis")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="keep the case directories here")
    parser.add_argument("--baseline", type=Path, metavar="PYTHON",
                        help="an interpreter with the code of the issue's day installed (module docstring)")
    args = parser.parse_args()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    for package in PACKAGES:
        compileall.compile_dir(ROOT / package, quiet=1)
    ilc = [sys.executable, "-m", "ilccli"]
    root = args.keep or Path(tempfile.mkdtemp(prefix="bench-pipeline-"))
    root.mkdir(parents=True, exist_ok=True)
    print(f"load average before: {load()} (cores: {os.cpu_count()})")
    print(f"this machine's ceiling for {args.jobs} processes: {core_ceiling(args.jobs):.2f}x ({args.jobs} copies of a "
          "CPU-bound task at once against one alone)")
    helps = [timed([*ilc, "--help"], env)[0] for _ in range(5)]
    print(f"ilc --help: best {min(helps):.2f} s, median {sorted(helps)[2]:.2f} s wall (target < 0.5 s)")
    reference_run, reference_report = 79.0, 34.0   # the figures, another machine
    if args.baseline is not None:
        if args.case != "thesis":
            parser.error("--baseline: the code of the issue's day runs the thesis case only")
        reference_run, reference_report = baseline(args.baseline, root, args.case, env)
    results = {}
    for jobs in (1, args.jobs):
        out = root / f"jobs{jobs}"
        shutil.rmtree(out, ignore_errors=True)
        results[jobs] = timed([*ilc, "-q", "run", args.case, "--out", str(out), "--jobs", str(jobs)], env)
        print(f"ilc run {args.case} --jobs {jobs}: {results[jobs][0]:.1f} s wall, {results[jobs][1]:.1f} s CPU "
              f"(load now {load()})")
    (w1, c1), (wn, cn) = results[1], results[args.jobs]
    print(f"--jobs {args.jobs} vs --jobs 1: wall ratio {w1 / wn:.2f}x (target >= 1.5x); first-run CPU {c1:.1f} s "
          f"= {100 * c1 / reference_run:.0f} % of {reference_run:.1f} s (target <= 40 %)")
    cached = [timed([*ilc, "-q", "run", args.case, "--out", str(root / f"jobs{args.jobs}")], env)[0]
              for _ in range(3)]
    print(f"cached rerun: best {min(cached):.2f} s, median {sorted(cached)[1]:.2f} s wall (target < 1 s; the "
          "first rerun after a run also hashes the outputs, later ones compare their identities)")
    for name, seconds in stage_seconds(root / "jobs1"):
        print(f"  --jobs 1 stage {name:20s} {seconds:6.1f} s wall")
    wall, cpu = timed([*ilc, "-q", "report", str(root / "jobs1")], env)
    print(f"report stage alone (ilc report, same figures and tables): {wall:.1f} s wall, {cpu:.1f} s CPU "
          f"= {100 * cpu / reference_report:.0f} % of {reference_report:.1f} s (target <= 20 %)")
    a, b = payloads(root / "jobs1"), payloads(root / f"jobs{args.jobs}")
    differ = sorted(k for k in a if a[k] != b.get(k))
    print(f"same run: {len(a)} artifacts compared, {len(differ)} differ{': ' + ', '.join(differ) if differ else ''}")
    print(f"load average after: {load()}")
    if args.keep is None:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
