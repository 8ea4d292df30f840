"""``ilc study STUDY.toml``: a grid or random sample of design and simulation values, or a large
Monte Carlo run, evaluated point by point on a Dask cluster (issue 13, item 7).

A point is one robust ILC design and its simulation: W1 = 1/(w1_tau s + 1) (thesis sec. 5.5),
W2 of (5.10) with ``w2_tau``, ``w2_r0``, ``w2_rinf``, the D-K design of ch. 5 on the nominal
plant (default the thesis's reduced link-2 model (4.11)), then ``iterations`` trials on the
plant (1 + delta W2) Gn with measurement noise ``noise`` (sec. 5.5). Its row: mu (the peak of
(5.1) of the controller used), the controller's order, whether robust performance holds, the
final RMS error, and convergence (RMS(e_K - e_{K-1}) <= rtol RMS(e_1), as for
:func:`ilc.monte_carlo`) and monotonicity. ``kind = "monte_carlo"`` instead runs
:func:`ilc.monte_carlo` of one design (default the thesis's own link-2 controller) in chunks
of ``chunk`` perturbations, chunk i drawn with seed ``seed + i``: the table has a row per
chunk and the summary the converged fraction over all samples. When ``controller`` is an
export artifact (``ilc export``, or a link's export of ``ilc run``), the run is that of the
exported digital controller, as ``ilc simulate`` runs it: the sections at the export's sample
time, its learning law, its plant and W2, and for a digital design the draws in the sampled set
(:func:`ilc.monte_carlo`, ``uncertainty="sampled"``).

Points are independent tasks. ``--scheduler local`` (default) starts a LocalCluster of worker
processes on the loopback interface for the run; ``--scheduler tcp://HOST:PORT`` uses a
running scheduler (``dask scheduler``, ``dask worker``: the workers need this toolkit
installed); ``--scheduler serial`` evaluates here, without Dask. A task returns plain numbers,
so the table does not depend on where a point ran. Each finished point is written at once
(``points/<n>.json`` beside the study's artifact, atomically): a rerun after an interruption
evaluates only the points without a result for the same study. The artifact ``study.json``
holds the table (one row per point, in the points' order), the parameters and a summary;
``study.html`` and ``study.pdf`` beside it are its report section (:mod:`reports.study`: mu over
a two-parameter grid, the convergence map, the table; ``--no-report`` skips them).

STUDY.toml::

    [study]
    name = "w1-w2"             # the study's directory: out/study-<name>/ (or --out)
    kind = "grid"              # "grid", "random" (samples points, uniform in [low, high]) or "monte_carlo"
    samples = 16               # random: points; monte_carlo: perturbations
    seed = 0

    [parameters]               # grid: the values of each; random: [low, high]; unset ones keep the base value
    w1_tau = [0.05, 0.09, 0.2]
    w2_rinf = [1.5, 2.0, 3.0]

    [settings]                 # every key optional: nominal, controller, max_iterations, max_order, check,
    iterations = 10            # amplitude, omega, duration, dt, iterations, rtol, chunk (DEFAULTS below)
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import logging
import math
from pathlib import Path
from typing import Any, Callable, Iterable

from ilcbase.errors import ConfigError

__all__ = ["register", "run", "load_study", "study_points", "evaluate_point", "evaluate_chunk", "PARAMETERS",
           "DEFAULTS"]

# Values a point may set, with the thesis's as the base (sec. 5.5, (5.10); delta of `ilc simulate`).
PARAMETERS = {"w1_tau": 0.09, "w2_tau": 0.01, "w2_r0": 0.5, "w2_rinf": 2.0, "delta": 0.5, "noise": 0.0}
DEFAULTS = {
    "nominal": "ilcdata:thesis-g2r.json",       # Gn: a model or `ilc reduce` artifact
    "controller": "ilcdata:thesis-controller.json",   # monte_carlo: the design to check
    "max_iterations": 4, "max_order": 6, "check": [1e-3, 1e5, 300],   # D-K iterations, reduced order, check grid
    "amplitude": 100.0, "omega": 0.1571, "duration": 20.0, "dt": 0.004,   # y_d of sec. 5.5
    "iterations": 10, "rtol": 1e-3, "chunk": 250,
}
KINDS = ("grid", "random", "monte_carlo")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "study", help="a grid or random sample of weights, Delta and noise (or a Monte Carlo run) on a Dask cluster",
        description="Evaluate every point of STUDY.toml (a robust ILC design and its trials, or chunks of a Monte "
        "Carlo run) as independent tasks and gather one table; finished points are kept, a rerun resumes.",
        # the file's format, as the module notes give it
        epilog="STUDY.toml, for example:\n" + __doc__.split("STUDY.toml::\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("study", type=Path, metavar="STUDY.toml")
    parser.add_argument("--out", type=Path, metavar="DIR", help="the study's directory (default out/study-<name>)")
    parser.add_argument("--scheduler", default="local", metavar="local|serial|tcp://HOST:PORT",
                        help="local: a LocalCluster on 127.0.0.1 for this run (default); serial: no Dask; "
                        "tcp://HOST:PORT: a running dask scheduler")
    parser.add_argument("--workers", type=_workers, metavar="N",
                        help="worker processes of the local cluster (default: the cores)")
    parser.add_argument("--no-report", action="store_true",
                        help="do not write study.html and study.pdf (the maps and the table) beside study.json")
    parser.set_defaults(handler=run)


def _workers(text: str) -> int:
    from .options import count

    return count("--workers")(text)


def run(args) -> int:
    from ilcbase.locks import case_lock

    study = load_study(args.study)
    out = args.out or Path("out") / f"study-{study['name']}"
    out.mkdir(parents=True, exist_ok=True)
    with case_lock(out):
        table = evaluate_study(study, out, _executor(args.scheduler, args.workers))
        path = _write(study, out, table)
        written = [] if args.no_report else _report(path, out)
    summary = _summary(study, table)
    print(f"study '{study['name']}': {len(table)} points, {summary['text']}")
    print(f"wrote {', '.join(str(p) for p in [path, *written])}")
    return 0


def _report(path: Path, out: Path) -> list[Path]:
    """The study's report section as its own small HTML and PDF (:func:`reports.study.write_study_report`)."""
    from ilcbase.artifacts import read_artifact
    from reports.study import write_study_report

    return write_study_report(read_artifact(path, "study").payload, out)


def load_study(path: str | Path) -> dict[str, Any]:
    """The checked study of a TOML file; errors name the file, the key and the value."""
    import tomllib

    path = Path(path)
    where = f"study '{path}'"
    if not path.is_file():
        raise ConfigError(f"{where}: file not found")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML ({exc})") from exc
    unknown = sorted(set(data) - {"study", "parameters", "settings"})
    if unknown:
        raise ConfigError(f"{where}: unknown table(s) {unknown}; expected [study], [parameters], [settings]")
    head = data.get("study", {})
    study = {"name": head.get("name", path.stem), "kind": head.get("kind", "grid"), "samples": head.get("samples", 0),
             "seed": head.get("seed", 0), "source": str(path)}
    if not isinstance(study["name"], str) or not study["name"].replace("-", "").replace("_", "").isalnum():
        raise ConfigError(f"{where}: 'study.name' = {study['name']!r}; expected letters, digits, '-' and '_'")
    if study["kind"] not in KINDS:
        raise ConfigError(f"{where}: 'study.kind' = {study['kind']!r}; expected one of {', '.join(KINDS)}")
    for key in ("samples", "seed"):
        value = study[key]
        if not isinstance(value, int) or isinstance(value, bool) or value < (1 if key == "samples" and study["kind"]
                                                                           != "grid" else 0):
            raise ConfigError(f"{where}: 'study.{key}' = {value!r}; expected a whole number"
                              f"{' >= 1' if key == 'samples' else ' >= 0'}")
    study["parameters"] = _parameters(data.get("parameters", {}), study["kind"], where)
    study["settings"] = _settings(data.get("settings", {}), where)
    return study


def _parameters(table: dict, kind: str, where: str) -> dict[str, list[float]]:
    unknown = sorted(set(table) - set(PARAMETERS))
    if unknown:
        raise ConfigError(f"{where}: unknown parameter(s) {unknown}; expected some of {', '.join(PARAMETERS)}")
    if kind == "monte_carlo":
        if table:
            raise ConfigError(f"{where}: a monte_carlo study has no [parameters]; it draws Delta itself")
        return {}
    if not table:
        raise ConfigError(f"{where}: [parameters] is empty; give at least one of {', '.join(PARAMETERS)}")
    checked = {}
    for key, values in table.items():
        ok = isinstance(values, list) and values and all(_number(v) for v in values)
        if kind == "random":
            ok = ok and len(values) == 2 and values[0] <= values[1]
        if not ok:
            expected = "[low, high] with low <= high" if kind == "random" else "a non-empty list of numbers"
            raise ConfigError(f"{where}: 'parameters.{key}' = {values!r}; expected {expected}")
        low, admissible = _RANGES[key]
        if not all(low(v) for v in values):
            raise ConfigError(f"{where}: 'parameters.{key}' = {values!r}; expected values {admissible}")
        checked[key] = [float(v) for v in values]
    return checked


_RANGES = {"w1_tau": (lambda v: v > 0, "> 0 (s)"), "w2_tau": (lambda v: v > 0, "> 0 (s)"),
           "w2_r0": (lambda v: v > 0, "> 0"), "w2_rinf": (lambda v: v > 0, "> 0"),
           "delta": (lambda v: -1 <= v <= 1, "in [-1, 1] (the admissible set)"), "noise": (lambda v: v >= 0, ">= 0")}


def _settings(table: dict, where: str) -> dict[str, Any]:
    unknown = sorted(set(table) - set(DEFAULTS))
    if unknown:
        raise ConfigError(f"{where}: unknown setting(s) {unknown}; expected some of {', '.join(DEFAULTS)}")
    settings = {**DEFAULTS, **table}
    for key, default in DEFAULTS.items():
        value = settings[key]
        if isinstance(default, str):
            ok = isinstance(value, str) and bool(value)
        elif isinstance(default, list):
            ok = isinstance(value, list) and len(value) == 3 and all(_number(v) for v in value) and 0 < value[0] < value[1]
        else:
            ok = _number(value) and value > 0 and (not isinstance(default, int) or float(value).is_integer())
        if not ok:
            raise ConfigError(f"{where}: 'settings.{key}' = {value!r}; expected a value like {default!r}")
    return settings


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def study_points(study: dict[str, Any]) -> list[dict[str, Any]]:
    """The study's points, in order: full parameter sets (grid: the product in [parameters]'s
    key order; random: uniform draws of numpy's default_rng(seed)), or Monte Carlo chunks."""
    import numpy as np

    if study["kind"] == "monte_carlo":
        size, total = int(study["settings"]["chunk"]), study["samples"]
        return [{"chunk": i, "samples": min(size, total - start), "seed": study["seed"] + i}
                for i, start in enumerate(range(0, total, size))]
    keys = list(study["parameters"])
    if study["kind"] == "grid":
        combos = itertools.product(*(study["parameters"][k] for k in keys))
    else:
        rng = np.random.default_rng(study["seed"])
        combos = [[float(rng.uniform(*study["parameters"][k])) for k in keys] for _ in range(study["samples"])]
    return [{**PARAMETERS, **dict(zip(keys, combo))} for combo in combos]


def _systems(settings: dict[str, Any]):
    """Gn and the check grid of a study's settings."""
    import numpy as np

    from ilcbase.artifacts import read_system

    low, high, points = settings["check"]
    return read_system(_resolve(settings["nominal"])), np.logspace(math.log10(low), math.log10(high), int(points))


def _resolve(name: str) -> Path:
    if name.startswith("ilcdata:"):
        import ilcdata

        return ilcdata.path(name.split(":", 1)[1])
    return Path(name)


def evaluate_point(point: dict[str, float], settings: dict[str, Any]) -> dict[str, Any]:
    """One design and its trials (see the module notes): the point's row, plain numbers."""
    import control
    import numpy as np

    from ilc import robust_ilc, sine_reference
    from robust import design_rilc, perturbed_plant, uncertainty_weight

    Gn, check = _systems(settings)
    W1 = control.tf([1.0], [point["w1_tau"], 1.0])
    W2 = uncertainty_weight(point["w2_tau"], point["w2_r0"], point["w2_rinf"])
    design = design_rilc(Gn, W1, W2, omega_check=check, max_iterations=int(settings["max_iterations"]),
                         max_reduced_order=int(settings["max_order"]))
    _, yd = sine_reference(settings["amplitude"], settings["omega"], settings["duration"], settings["dt"])
    trials = robust_ilc(perturbed_plant(Gn, W2, point["delta"]), design.controller, W1, yd, settings["dt"],
                        int(settings["iterations"]), noise=point["noise"] or None, seed=0)
    change = trials.final_change
    return {"mu": float(design.mu_peak), "order": int(design.controller.nstates), "rp": bool(design.rp_achieved),
            "rms": float(trials.rms[-1]), "converged": bool(change is not None and change <= settings["rtol"]
                                                            and np.isfinite(trials.rms[-1])),
            "monotone": bool(trials.monotone)}


def evaluate_chunk(chunk: dict[str, int], settings: dict[str, Any]) -> dict[str, Any]:
    """One chunk of the Monte Carlo run of ``settings['controller']``: counts and the worst RMS."""
    import numpy as np

    from ilc import monte_carlo, sine_reference
    from ilcbase.artifacts import read_system
    from robust import performance_weight, uncertainty_weight

    source = _resolve(settings["controller"])
    exported = _export(source, settings["dt"])
    if exported is not None:
        Gn, C, W1, W2, uncertainty = exported
    else:
        Gn, _ = _systems(settings)
        C, W1, uncertainty = read_system(source), performance_weight("thesis"), "continuous"
        W2 = uncertainty_weight(PARAMETERS["w2_tau"], PARAMETERS["w2_r0"], PARAMETERS["w2_rinf"])
    _, yd = sine_reference(settings["amplitude"], settings["omega"], settings["duration"], settings["dt"])
    result = monte_carlo(Gn, C, W1, W2, yd, settings["dt"], int(settings["iterations"]),
                         samples=chunk["samples"], seed=chunk["seed"], rtol=settings["rtol"], uncertainty=uncertainty)
    final = result.rms[:, -1]
    return {"samples": int(chunk["samples"]), "converged": int(np.sum(result.converged)),
            "stable": int(np.sum(result.stable)), "monotone": int(np.sum(result.monotone)),
            "worst_rms": float(np.nanmax(final)) if np.any(np.isfinite(final)) else float("nan")}


def _export(path: Path, dt: float):
    """(Gn, sections, learning law, W2, uncertainty set) of an export artifact, else None."""
    from ilcbase.artifacts import decode_system, read_artifact
    from robust import DiscreteController, LearningLaw, learning_law

    artifact = read_artifact(path, ("controller", "model", "export"))
    if artifact.kind != "export":
        return None
    payload = artifact.payload
    missing = [key for key in ("plant", "w2") if payload.get(key) is None]
    if missing or (payload.get("learning") is None and payload.get("w1") is None):
        raise ConfigError(f"'settings.controller' = '{path}': an export without {missing or ['learning', 'w1']}; "
                          "the Monte Carlo needs the plant, W2 and the learning law the design was made for")
    discrete = DiscreteController.from_dict(payload)
    if not math.isclose(discrete.dt, dt, rel_tol=1e-12):
        raise ConfigError(f"'settings.dt' = {dt!r}: the export '{path}' runs at dt = {discrete.dt:g} s; set "
                          f"settings.dt = {discrete.dt:g}")
    where = f"artifact '{path}', field"
    law = LearningLaw.from_dict(payload["learning"]) if payload.get("learning") is not None else \
        learning_law(decode_system(payload["w1"], f"{where} 'w1'"), dt)
    uncertainty = "sampled" if discrete.source == "discrete design" else "continuous"
    return (decode_system(payload["plant"], f"{where} 'plant'"), discrete.implementation, law,
            decode_system(payload["w2"], f"{where} 'w2'"), uncertainty)


def _task(item: tuple[dict, dict, str]) -> dict[str, Any]:
    point, settings, kind = item
    return (evaluate_chunk if kind == "monte_carlo" else evaluate_point)(point, settings)


def evaluate_study(study: dict[str, Any], out: Path, executor: Callable) -> list[dict[str, Any]]:
    """Every point's row, in the points' order; points with a result in ``out/points`` for this
    study are not evaluated again, each new one is written as it finishes."""
    from ilcbase.artifacts import read_artifact, write_artifact
    from ilcbase.errors import ArtifactError
    from ilcbase.progress import progress, status

    points, digest = study_points(study), _digest(study)
    rows: dict[int, dict] = {}
    for index in range(len(points)):
        path = out / "points" / f"{index}.json"
        try:
            saved = read_artifact(path, "study-point").payload if path.is_file() else None
        except ArtifactError:
            saved = None   # damaged: evaluated again
        if saved and saved["study"] == digest and saved["point"] == points[index]:
            rows[index] = saved["row"]
    todo = [i for i in range(len(points)) if i not in rows]
    if rows:
        status(f"study {study['name']}: {len(rows)} of {len(points)} points kept from an earlier run of the same "
               f"study, {len(todo)} to evaluate")
    finished = executor([(points[i], study["settings"], study["kind"]) for i in todo])
    for index, row in progress(_in_order(todo, finished), total=len(todo), desc=f"study {study['name']}",
                               unit="point"):
        write_artifact(out / "points" / f"{index}.json", "study-point",
                       {"study": digest, "index": index, "point": points[index], "row": row})
        rows[index] = row
    return [{**points[i], **rows[i]} for i in range(len(points))]


def _in_order(todo: list[int], finished: Iterable[tuple[int, dict]]):
    """(point index, row) as each task finishes (the executor yields (position in todo, row))."""
    for position, row in finished:
        yield todo[position], row


def _digest(study: dict[str, Any]) -> str:
    """What a point's result depends on besides the point: the kind and the settings."""
    text = json.dumps({"kind": study["kind"], "settings": study["settings"]}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _executor(scheduler: str, workers: int | None) -> Callable:
    """A function of the task list that yields (position, row) as tasks finish."""
    if scheduler == "serial":
        return lambda items: ((i, _task(item)) for i, item in enumerate(items))
    if scheduler != "local" and not scheduler.startswith("tcp://"):
        raise ConfigError(f"--scheduler {scheduler!r}: expected local, serial or tcp://HOST:PORT")
    return lambda items: _on_dask(items, scheduler, workers)


def _on_dask(items: list, scheduler: str, workers: int | None):
    """Run the tasks on Dask: a LocalCluster of processes on 127.0.0.1 for this run, or a
    running scheduler's workers; yields (position, row) as they finish."""
    if not items:
        return
    from dask.distributed import Client, LocalCluster, as_completed

    from .parallel import default_jobs

    cluster = None
    # the nanny's notes on stopping workers are not the user's business
    logging.getLogger("distributed").setLevel(logging.ERROR)
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers or default_jobs(), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
    try:
        with Client(cluster if cluster is not None else scheduler, timeout=30) as client:
            futures = client.map(_task, items, pure=False)
            position = {future.key: i for i, future in enumerate(futures)}
            for future, row in as_completed(futures, with_results=True):
                yield position[future.key], row
    finally:
        if cluster is not None:
            cluster.close()


def _summary(study: dict[str, Any], table: list[dict]) -> dict[str, Any]:
    if study["kind"] == "monte_carlo":
        samples = sum(r["samples"] for r in table)
        converged = sum(r["converged"] for r in table)
        return {"samples": samples, "converged": converged, "fraction_converged": converged / samples,
                "text": f"{converged} of {samples} Monte Carlo samples converged ({100 * converged / samples:.2f} %)"}
    good = sum(r["converged"] for r in table)
    mus = [r["mu"] for r in table]
    return {"points": len(table), "converged": good, "rp_achieved": sum(r["rp"] for r in table),
            "mu_min": min(mus), "mu_max": max(mus),
            "text": f"{good} converged, robust performance at {sum(r['rp'] for r in table)}, "
                    f"mu {min(mus):.4g}..{max(mus):.4g}"}


def _write(study: dict[str, Any], out: Path, table: list[dict]) -> Path:
    from ilcbase.artifacts import write_artifact

    summary = _summary(study, table)
    return write_artifact(out / "study.json", "study", {
        "name": study["name"], "kind": study["kind"], "parameters": study["parameters"],
        "settings": study["settings"], "seed": study["seed"], "columns": list(table[0]) if table else [],
        "table": table, "summary": {k: v for k, v in summary.items() if k != "text"}},
        inputs={"study": study["source"]})

