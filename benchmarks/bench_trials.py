"""Benchmark: robust ILC trials on long records, and the Monte Carlo of ``ilc run`` (issue 13).

Run by hand on a quiet machine::

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_trials.py [--part long|mc|rig|all] [--samples 1000000]
        [--trials 30] [--draws 200]

Long records (issue 13 item 6): the thesis run (Delta = 0.5, W1 = 1/(0.09 s + 1), 4 ms) on a
record of ``--samples`` samples of y_d = 100 sin(0.1571 t), ``--trials`` trials:
- today's path: ``robust_ilc(method="fft")`` (Markov parameters of the horizon, FFT convolution
  per trial, every trial kept, the limit (5.2) by ``forced_response``);
- the recursive path: ``robust_ilc(method="recursive", keep="norms", keep_trials=(1, K))``.
Each runs in its own process (so that the peak resident memory, ``ru_maxrss``, is its own),
after a warm-up on 50 samples (imports; numba's cached kernel loads), then twice: with 1 trial
and with K, so that the per-trial time is (T_K - T_1) / (K - 1) and the
setup (sampling, limit, contraction) is T_1 minus one trial. The RMS of every trial of the two
paths is compared.

Monte Carlo (issue 13 item 2): ``ilc.monte_carlo`` with ``--draws`` draws in the sampled set
(the default of ``ilc run`` for an export), 30 trials of 5,001 samples, on the thesis
controller at 4 ms (Tustin) and its learning law, or with ``--export`` the systems of an export
artifact (a run's ``link2/export/export.json``: what ``ilc run`` draws 200 times):
``method="fft"`` (today) against the default (``"batch"``: the draws' trials vectorized), CPU
time of each in this process, and the largest difference of the RMS histories
and contraction peaks, relative.

Rig trial (``--part rig``): one trial of the digital loop with the rig's effects (quantization
0.01 deg, noise 0.02 deg, saturation 10 V; 5,001 samples, the thesis controller at 4 ms and
Delta = 0.5), the Python reference loop against the compiled kernel (``ilc.rig_trial``,
``kernel="python"`` / ``"compiled"``), CPU per trial of each in this process, and whether the
samples are identical (they do the same operations in the same order).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np


def _thesis():
    import ilcdata

    Gn, C, W2, W1 = (ilcdata.load_model(n) for n in ("thesis-g2r", "thesis-controller", "thesis-w2", "thesis-w1"))
    return Gn, C, W2, W1


def child(method: str, samples: int, trials: int) -> None:
    """One path in this process: times with 1 and with K trials, the peak RSS, the RMS history."""
    from ilc import robust_ilc

    Gn, C, W2, W1 = _thesis()
    G = (1 + 0.5 * W2) * Gn
    dt = 0.004
    yd = 100.0 * np.sin(0.1571 * dt * np.arange(samples))
    robust_ilc(G, C, W1, yd[:50], dt, 1, method=method)   # imports, and the kernel's cache load: not timed
    times = []
    for K in (1, trials):
        options = {} if method == "fft" else {"keep": "norms", "keep_trials": (1, K)}
        start = time.perf_counter()
        run = robust_ilc(G, C, W1, yd, dt, K, method=method, **options)
        times.append(time.perf_counter() - start)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0   # kB on Linux
    print(json.dumps({"times": times, "peak": peak, "rms": run.rms.tolist(), "limit_rms": run.limit_rms,
                      "rows": int(run.errors.shape[0])}))


def long_part(samples: int, trials: int) -> None:
    results = {}
    for method in ("fft", "recursive"):
        out = subprocess.run([sys.executable, __file__, "--child", method, str(samples), str(trials)],
                             capture_output=True, text=True, check=True)
        results[method] = json.loads(out.stdout.strip().splitlines()[-1])
    for method, label in (("fft", "today (fft, all trials kept)"), ("recursive", "recursive, keep='norms'")):
        r = results[method]
        t1, tk = r["times"]
        per_trial = (tk - t1) / max(trials - 1, 1)
        r["per_trial"] = per_trial
        print(f"  {label:32s}: {trials} trials {tk:7.2f} s, per trial {per_trial:.3f} s, "
              f"setup {t1 - per_trial:6.2f} s, "
              f"peak RSS {r['peak'] / 2**30:.2f} GiB, signal rows kept {r['rows']}")
    old, new = results["fft"], results["recursive"]
    diff = np.max(np.abs(np.subtract(new["rms"], old["rms"])) / np.abs(old["rms"]))
    limit = abs(new["limit_rms"] - old["limit_rms"]) / abs(old["limit_rms"])
    print(f"  per-trial ratio {old['per_trial'] / new['per_trial']:.2f}x, end-to-end ratio "
          f"{old['times'][1] / new['times'][1]:.2f}x, peak memory ratio {old['peak'] / new['peak']:.1f}x; "
          f"max relative RMS difference {diff:.2e}, limit RMS {limit:.2e} (target <= 1e-9)")


def _exported(path):
    """Gn, the sections, the learning law and W2 of an export artifact (what ``ilc run`` simulates)."""
    from ilcbase.artifacts import decode_system, read_artifact
    from robust import read_export, read_learning

    payload = read_artifact(path, "export").payload
    return (decode_system(payload["plant"], "plant"), read_export(path).implementation, read_learning(path),
            decode_system(payload["w2"], "w2"))


def mc_part(draws: int, export) -> None:
    from ilc import monte_carlo
    from robust import discretize, learning_law

    dt = 0.004
    yd = 100.0 * np.sin(0.1571 * dt * np.arange(5001))
    if export:
        Gn, Cd, law, W2 = _exported(export)
    else:
        Gn, C, W2, W1 = _thesis()
        Cd, law = discretize(C, dt).implementation, learning_law(W1, dt)
    monte_carlo(Gn, Cd, law, W2, yd[:50], dt, 2, samples=2, uncertainty="sampled")   # compile / load the kernel
    runs, cpu = {}, {}
    for method in ("fft", "batch"):
        start = time.process_time()
        runs[method] = monte_carlo(Gn, Cd, law, W2, yd, dt, 30, samples=draws, uncertainty="sampled", method=method)
        cpu[method] = time.process_time() - start
    old, new = runs["fft"], runs["batch"]
    diff = np.nanmax(np.abs(new.rms - old.rms) / np.abs(old.rms))
    peak = np.nanmax(np.abs(new.contraction_peak - old.contraction_peak) / np.abs(old.contraction_peak))
    print(f"  today (fft): {cpu['fft']:.2f} s CPU; batch (the default): {cpu['batch']:.2f} s CPU; ratio "
          f"{cpu['fft'] / cpu['batch']:.2f}x; converged {new.fraction_converged:.3f} (today "
          f"{old.fraction_converged:.3f}); max relative difference: RMS {diff:.2e}, contraction peak {peak:.2e}")


def rig_part(repeats: int = 5) -> None:
    from ilc import rig_trial
    from ilc.rig import RigEffects
    from ilc.sampled import digital_loop
    from robust import discretize

    Gn, C, W2, _ = _thesis()
    dt = 0.004
    yd = 100.0 * np.sin(0.1571 * dt * np.arange(5001))
    loop = digital_loop((1 + 0.5 * W2) * Gn, discretize(C, dt).implementation, dt, yd.size)
    effects = RigEffects(quantization=0.01, noise=0.02, saturation=10.0)
    rng = np.random.default_rng(0)
    V, noise = 2.0 * rng.standard_normal(yd.size), 0.02 * rng.standard_normal(yd.size)
    rig_trial(loop, yd[:10], V[:10], effects, noise[:10])   # load the kernel: not timed
    cpu, out = {}, {}
    for kernel in ("python", "compiled"):
        start = time.process_time()
        for _ in range(repeats):
            out[kernel] = rig_trial(loop, yd, V, effects, noise, kernel=kernel)
        cpu[kernel] = (time.process_time() - start) / repeats
    same = all(np.array_equal(a, b) for a, b in zip(out["python"], out["compiled"]))
    print(f"  python loop {cpu['python'] * 1e3:.1f} ms CPU per trial; compiled {cpu['compiled'] * 1e3:.2f} ms; "
          f"ratio {cpu['python'] / cpu['compiled']:.0f}x; samples identical: {same}")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("long", "mc", "rig", "all"), default="all")
    parser.add_argument("--samples", type=int, default=1_000_000, help="samples of the long record")
    parser.add_argument("--trials", type=int, default=30, help="trials of the long record")
    parser.add_argument("--draws", type=int, default=200, help="Monte Carlo draws")
    parser.add_argument("--export", help="Monte Carlo of this export artifact (e.g. an ilc run's "
                        "link2/export/export.json) instead of the Tustin thesis controller")
    args = parser.parse_args()
    print(f"load: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min); "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    if args.part in ("long", "all"):
        print(f"long record: {args.samples} samples, {args.trials} trials")
        long_part(args.samples, args.trials)
    if args.part in ("mc", "all"):
        print(f"Monte Carlo of {args.export or 'the thesis controller at 4 ms'}: {args.draws} draws, sampled set, "
              "30 trials x 5001 samples")
        mc_part(args.draws, args.export)
    if args.part in ("rig", "all"):
        print("rig trial: 5001 samples, quantization 0.01 deg, noise 0.02 deg, saturation 10 V")
        rig_part()


if __name__ == "__main__":
    main()
