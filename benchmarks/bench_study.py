"""``ilc study`` over an 8 x 8 grid of W1 time constant x W2 high-frequency gain on the thesis
link 2: a LocalCluster of 2 workers against 1, and the table against serial evaluation (issue 13).

    python benchmarks/bench_study.py [--size 8] [--workers 2] [--no-serial]

Each run is ``ilc study`` in a fresh process on a fresh directory, in the same session; the
cluster start (worker processes importing the toolkit) is inside the timing, as a user sees
it. The design is the study's (D-K with ``max_iterations`` below, reduced orders up to 6) on
the thesis's reduced model (4.11), the trials 10 of 20 s at 4 ms. Target: 2 workers >= 1.7x
1 worker on a 2-core machine with nothing else running (the load is printed); equal tables.

``--monte-carlo [EXPORT.json]``: instead, the 10,000-sample Monte Carlo of the thesis link-2
design as exported (issue 13): ``ilc study`` of kind ``monte_carlo`` on the export artifact of
link 2 (default: made first by ``ilc run thesis`` in a temporary directory, timed apart), 30
trials of 20 s at 4 ms with the export's sections, learning law, plant and W2, drawn in the
sampled set (the export is a digital design); ``--samples``, ``--workers``. Prints the
converged fraction, the worst final RMS, the wall time and the workers.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STUDY = """
[study]
name = "bench"
kind = "grid"
[parameters]
w1_tau = {w1}
w2_rinf = {w2}
[settings]
max_iterations = 2
iterations = 10
duration = 20.0
"""


def run(argv, env) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def table(out: Path) -> list:
    return json.loads((out / "study.json").read_text())["payload"]["table"]


def compare(a: list, b: list, what: str) -> None:
    """Whether two tables are equal; if not, the rows and columns that differ and by how much."""
    if a == b:
        print(f"tables equal ({what}): True")
        return
    print(f"tables equal ({what}): False")
    for index, (x, y) in enumerate(zip(a, b)):
        for key in x:
            if x[key] != y[key]:
                print(f"  row {index} {key}: {x[key]!r} vs {y[key]!r}")


MONTE_CARLO = """
[study]
name = "mc-export"
kind = "monte_carlo"
samples = {samples}
seed = 0
[settings]
controller = "{export}"
iterations = 30
duration = 20.0
chunk = 250
"""


def monte_carlo(export: Path | None, samples: int, workers: int, root: Path, env) -> None:
    if export is None:
        seconds = run([sys.executable, "-m", "ilccli", "-q", "run", "thesis", "--out", str(root / "run")], env)
        export = root / "run" / "link2" / "export" / "export.json"
        print(f"  ilc run thesis (to make the link-2 export): {seconds:.1f} s wall")
    (root / "mc.toml").write_text(MONTE_CARLO.format(samples=samples, export=export))
    print(f"Monte Carlo of {export}: {samples} samples, {workers} worker(s), load before {os.getloadavg()[0]:.2f}")
    seconds = run([sys.executable, "-m", "ilccli", "-q", "study", str(root / "mc.toml"), "--workers", str(workers),
                   "--out", str(root / "mc"), "--no-report"], env)
    payload = json.loads((root / "mc" / "study.json").read_text())["payload"]
    summary, rows = payload["summary"], payload["table"]
    print(f"  {summary['converged']} of {summary['samples']} converged ({100 * summary['fraction_converged']:.2f} %), "
          f"{sum(r['stable'] for r in rows)} stable, worst final RMS {max(r['worst_rms'] for r in rows):.4g} deg; "
          f"{seconds:.1f} s wall on {workers} LocalCluster worker(s) (load after {os.getloadavg()[0]:.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-serial", action="store_true", help="skip the serial evaluation")
    parser.add_argument("--monte-carlo", nargs="?", const="run", metavar="EXPORT.json",
                        help="the Monte Carlo of the link-2 export instead of the grid (default: made by ilc run)")
    parser.add_argument("--samples", type=int, default=10_000, help="Monte Carlo samples")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench-study-"))
    if args.monte_carlo:
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        export = None if args.monte_carlo == "run" else Path(args.monte_carlo).resolve()
        monte_carlo(export, args.samples, args.workers, root, env)
        shutil.rmtree(root, ignore_errors=True)
        return
    w1 = np.round(np.geomspace(0.03, 0.3, args.size), 4).tolist()
    w2 = np.round(np.linspace(1.2, 4.0, args.size), 4).tolist()
    (root / "study.toml").write_text(STUDY.format(w1=w1, w2=w2))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    ilc = [sys.executable, "-m", "ilccli", "-q", "study", str(root / "study.toml")]
    print(f"{args.size} x {args.size} grid, load average before: {os.getloadavg()[0]:.2f} (cores {os.cpu_count()})")
    times = {}
    for workers in (1, args.workers):
        times[workers] = run([*ilc, "--workers", str(workers), "--out", str(root / f"w{workers}")], env)
        print(f"  LocalCluster, {workers} worker(s): {times[workers]:.1f} s wall (load {os.getloadavg()[0]:.2f})")
    print(f"{args.workers} workers vs 1: {times[1] / times[args.workers]:.2f}x (target >= 1.7x)")
    compare(table(root / "w1"), table(root / f"w{args.workers}"), f"1 vs {args.workers} workers")
    if not args.no_serial:
        seconds = run([*ilc, "--scheduler", "serial", "--out", str(root / "serial")], env)
        print(f"  serial: {seconds:.1f} s wall")
        compare(table(root / "serial"), table(root / "w1"), "serial vs 1 worker")
    rows = table(root / "w1")
    print(f"mu over the grid {min(r['mu'] for r in rows):.4g}..{max(r['mu'] for r in rows):.4g}, "
          f"converged {sum(r['converged'] for r in rows)} of {len(rows)}")
    shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
