"""Ranges, choices, files and memory of a merged configuration (issue 12, item 6).

:func:`ilccli.configuration.merge_config` has checked every key and type; this module checks
every value: numbers in range, strings among their choices, names that stay inside the output
directory, record and model files that exist, weights that parse, and a run whose arrays fit
in memory (estimated before any work, from trial counts and lengths). The first problem raises
a :class:`~ilcbase.errors.ConfigError` naming the key as written, the value and what is expected.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any, Callable

from ilcbase.errors import ConfigError
from sysid.arx import order_range
from sysid.candidates import FITS
from sysid.controller import DISCRETIZATIONS
from sysid.identify import ROUTES
from sysid.selection import SELECTION_RULES

from .configuration import LINK_STAGES

__all__ = ["check_config", "memory_estimate", "ADAPTIVE_VARIANTS", "ARM_DESIGNS", "EXPORT_FORMATS", "RESERVED_GROUPS"]

ADAPTIVE_VARIANTS = ("sgn", "filtered", "sat", "sgn-noise")
EXPORT_FORMATS = ("json", "mat", "c")
RESERVED_GROUPS = ("thesis", "arm", "report")
ARM_DESIGNS = ("decentralized", "mimo")
# What each link stage needs before it (the pipeline's DAG, thesis chapters 4 and 5).
# The simulate stage runs the exported controller, so it needs "export".
NEEDS = {"identify": (), "reduce": ("identify",), "design": ("reduce",), "analyze": ("design",),
         "export": ("design",), "simulate": ("export",)}
_CASE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
_LINK_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")
_VARIANT_NAME = re.compile(r"[a-z][a-z0-9_]*")
_C_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_RESERVED_VARIANTS = ("filter", "truth", "rig")
# Arrays a run may hold at once, as a fraction of the machine's memory.
_MEMORY_FRACTION = 0.5


def check_config(config: dict[str, Any], where: str, *, weights: bool = True) -> None:
    """Raise ConfigError for the first value out of range, choice, or memory.

    ``weights=False`` leaves out whether each weight is a stable, proper system: building it
    loads python-control (seconds), which a run whose stages are all cached need not
    (:func:`ilccli.configuration.check_weights_once`).
    """
    problem = _Problems(where, weights)
    _case(config, problem)
    for table in ("identify", "reduce", "design", "analyze", "export", "simulate"):
        _STAGE_CHECKS[table](config[table], table, problem)
    for name, link in config["links"].items():
        _link(name, link, problem)
    _adaptive(config["adaptive"], problem)
    _arm(config["arm"], problem)
    _memory(config, problem)
    if not (config["links"] or config["adaptive"]["enabled"] or config["analyze"]["thesis_controller"]
            or config["arm"]["enabled"]):
        problem("links", {}, "at least one [links.NAME] table (or adaptive.enabled = true, or arm.enabled = true)")


class _Problems:
    """Raises the error for one key, naming where the configuration came from."""

    def __init__(self, where: str, weights: bool = True):
        self.where = where
        self.weights = weights

    def __call__(self, key: str, value: Any, expected: str):
        raise ConfigError(f"{self.where}: '{key}' = {value!r}; expected {expected}")

    def check(self, ok: bool, key: str, value: Any, expected: str):
        if not ok:
            self(key, value, expected)


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _at_least(table, key, low, prefix, problem, *, integer=True):
    value = table[key]
    ok = (isinstance(value, int) if integer else _number(value)) and value >= low
    problem.check(ok, f"{prefix}.{key}", value, f"{'an integer' if integer else 'a number'} >= {low:g}")


def _positive(table, key, prefix, problem):
    value = table[key]
    problem.check(_number(value) and value > 0, f"{prefix}.{key}", value, "a positive number")


def _choice(table, key, choices, prefix, problem):
    problem.check(table[key] in choices, f"{prefix}.{key}", table[key], f"one of {', '.join(map(repr, choices))}")


def _case(config, problem):
    case = config["case"]
    problem.check(bool(_CASE_NAME.fullmatch(case["name"])), "case.name", case["name"],
                  "a directory name inside out/: letters, digits, '.', '-', '_', starting with a letter or digit "
                  "(no '/', no '..')")
    _stage_list(case["stages"], "case.stages", problem)


def _stage_list(stages, key, problem):
    for stage in stages:
        problem.check(stage in LINK_STAGES, key, stages, f"stages among {', '.join(map(repr, LINK_STAGES))}")
    problem.check(len(set(stages)) == len(stages), key, stages, "each stage once")


def _link(name, link, problem):
    prefix = f"links.{name}"
    problem.check(bool(_LINK_NAME.fullmatch(name)) and name not in RESERVED_GROUPS, prefix, name,
                  "a link name of letters, digits, '-' and '_' starting with a letter, not "
                  + ", ".join(map(repr, RESERVED_GROUPS)))
    for table in _STAGE_CHECKS:
        _STAGE_CHECKS[table](link[table], f"{prefix}.{table}", problem)
    stages = link["stages"]
    _stage_list(stages, f"{prefix}.stages", problem)
    for stage in stages:
        for need in NEEDS[stage]:
            problem.check(need in stages, f"{prefix}.stages", stages, f"'{need}' too: '{stage}' needs it")
    if "identify" in stages:
        for key in ("estimation", "validation"):
            _file(link[key], f"{prefix}.{key}", problem, required=True)
    if link["controller"] and Path(link["controller"]).is_absolute():
        _file(link["controller"], f"{prefix}.controller", problem, required=True)
    _file(link["truth"], f"{prefix}.truth", problem)
    _choice(link, "discretization", DISCRETIZATIONS, prefix, problem)
    _choice(link, "thesis_link", (0, 1, 2), prefix, problem)
    if "dt" in link:
        _positive(link, "dt", prefix, problem)
    _sample_times(link, prefix, problem)


def _sample_times(link, prefix, problem):
    """A digital design needs the rate it is exported at; the trials run at the export's rate."""
    exported = link["export"].get("dt", link.get("dt"))
    if "design" in link["stages"] and not link["design"]["continuous"]:
        problem.check(exported is not None, f"{prefix}.design.continuous", False,
                      f"true, or a sample time for the digital design: {prefix}.dt (or export.dt); the link's "
                      "records give none")
    sim = link["simulate"]
    if "simulate" in link["stages"] and "dt" in sim and exported is not None:
        problem.check(math.isclose(sim["dt"], exported, rel_tol=1e-12), f"{prefix}.simulate.dt", sim["dt"],
                      f"the export's sample time {exported:g} s (the trials run the exported controller), or no "
                      "simulate.dt")
    if "simulate" in link["stages"] and sim["reference"]:
        _reference(sim["reference"], f"{prefix}.simulate.reference", sim.get("dt", exported), problem)


def _reference(path, key, dt, problem):
    """A reference file `ilc simulate --reference` reads, at the trials' sample time when known."""
    from ilcbase.errors import DataError

    from ilc import read_reference

    _file(path, key, problem, required=True)
    try:
        read_reference(path, dt)
    except DataError as exc:
        problem(key, path, f"a reference file: CSV with columns t (s) and y_d (deg) sampled at the trials' dt "
                f"from t = 0 ({_first_line(exc)})")


def _reference_samples(sim, dt) -> int:
    """Samples per trial: the reference file's, or those of the sine's duration."""
    if sim["reference"]:
        from ilc import read_reference

        return read_reference(sim["reference"], None)[1].size
    return int(sim["duration"] / dt) + 1


def _file(path, key, problem, required=False):
    if not path:
        problem.check(not required, key, path, "a file (path relative to the configuration file)")
    else:
        problem.check(Path(path).is_file(), key, path, "an existing file (paths are relative to the configuration file)")


def _identify(table, prefix, problem):
    try:
        order_range(table["orders"])
    except ConfigError as exc:
        problem(f"{prefix}.orders", table["orders"], f"LOW:HIGH with 1 <= LOW <= HIGH, e.g. 3:15 ({_first_line(exc)})")
    _choice(table, "route", ROUTES, prefix, problem)
    _choice(table, "select", SELECTION_RULES, prefix, problem)
    _at_least(table, "tolerance", 0, prefix, problem, integer=False)
    fits = [f.strip() for f in table["fits"].split(",")] if table["fits"] else []
    problem.check(all(f in FITS for f in fits) and len(set(fits)) == len(fits), f"{prefix}.fits", table["fits"],
                  f"\"\" or comma-separated kinds of fit among {', '.join(FITS)}, each once, e.g. \"arx,oe\"")
    problem.check(table["friction"] in ("auto", "none") or _level(table["friction"]), f"{prefix}.friction",
                  table["friction"], "\"auto\", \"none\" or a friction level in V >= 0 as text, e.g. \"0.3\"")
    _at_least(table, "bootstrap", 0, prefix, problem)
    _at_least(table, "seed", 0, prefix, problem)
    problem.check(_number(table["dc_accuracy"]) and 0 < table["dc_accuracy"] < 1, f"{prefix}.dc_accuracy",
                  table["dc_accuracy"], "a relative accuracy between 0 and 1, e.g. 0.03")


def _level(text: str) -> bool:
    try:
        return math.isfinite(float(text)) and float(text) >= 0
    except ValueError:
        return False


def _reduce(table, prefix, problem):
    _at_least(table, "order", 1, prefix, problem)
    _choice(table, "method", ("spa", "truncate"), prefix, problem)


def _design(table, prefix, problem):
    from .options import frequency_grid

    _weight(table["w1"], f"{prefix}.w1", problem)
    if table["w2"] != "cover":
        _weight(table["w2"], f"{prefix}.w2", problem)
    _at_least(table, "cover_order", 0, prefix, problem)
    if table["cover_minimum"]:
        _weight(table["cover_minimum"], f"{prefix}.cover_minimum", problem)
    _at_least(table, "max_iterations", 1, prefix, problem)
    _at_least(table, "max_order", 1, prefix, problem)
    problem.check(_number(table["reduce_rtol"]) and 0 < table["reduce_rtol"] < 1, f"{prefix}.reduce_rtol",
                  table["reduce_rtol"], "a number between 0 and 1 (the tolerated relative rise of the mu peak)")
    try:
        frequency_grid(table["omega_check"], f"{prefix}.omega_check", min_points=10)
    except ConfigError as exc:
        problem(f"{prefix}.omega_check", table["omega_check"],
                f"LOW:HIGH:N with 0 < LOW < HIGH, N >= 10 ({_first_line(exc)})")


def _analyze(table, prefix, problem):
    _at_least(table, "filter", 0, prefix, problem, integer=False)


def _export(table, prefix, problem):
    formats = [f.strip() for f in table["formats"].split(",")]
    problem.check(all(f in EXPORT_FORMATS for f in formats) and len(set(formats)) == len(formats),
                  f"{prefix}.formats", table["formats"],
                  f"comma-separated formats among {', '.join(EXPORT_FORMATS)}, each once, e.g. \"json,mat,c\"")
    problem.check(bool(_C_NAME.fullmatch(table["name"])), f"{prefix}.name", table["name"],
                  "a C identifier (letters, digits, '_', not starting with a digit)")
    _at_least(table, "prewarp", 0, prefix, problem, integer=False)
    if "dt" in table:
        _positive(table, "dt", prefix, problem)


def _simulate(table, prefix, problem):
    for key in ("amplitude", "frequency", "duration"):
        _positive(table, key, prefix, problem)
    if table["reference"]:
        _reference(table["reference"], f"{prefix}.reference", None, problem)
    if "dt" in table:
        _positive(table, "dt", prefix, problem)
        problem.check(table["dt"] < table["duration"], f"{prefix}.dt", table["dt"],
                      f"a sample time shorter than the trial (duration {table['duration']:g} s)")
    problem.check(_number(table["delta"]) and -1 <= table["delta"] <= 1, f"{prefix}.delta", table["delta"],
                  "a number in [-1, 1] (the admissible Delta the design covers)")
    _at_least(table, "iterations", 1, prefix, problem)
    for key in ("quantization", "noise", "saturation"):
        _at_least(table, key, 0, prefix, problem, integer=False)
    amplitudes = table["rig_amplitudes"]
    problem.check(all(_number(a) and a > 0 for a in amplitudes) and len(set(amplitudes)) == len(amplitudes),
                  f"{prefix}.rig_amplitudes", amplitudes, "positive amplitudes in degrees, each once, e.g. [50.0]")
    _at_least(table, "monte_carlo", 0, prefix, problem)
    _at_least(table, "seed", 0, prefix, problem)
    problem.check(bool(table["w1"]), f"{prefix}.w1", table["w1"], "at least one learning filter, e.g. { design = \"\" }")
    for name, spec in table["w1"].items():
        problem.check(bool(_VARIANT_NAME.fullmatch(name)) and name not in _RESERVED_VARIANTS, f"{prefix}.w1", name,
                      "names of lower-case letters, digits and '_', not 'filter', 'truth' or 'rig'")
        if spec:
            _weight(spec, f"{prefix}.w1.{name}", problem)
    if table["filter"]:
        _weight(table["filter"], f"{prefix}.filter", problem, low_pass=True)


def _adaptive(table, problem):
    prefix = "adaptive"
    _at_least(table, "iterations", 1, prefix, problem)
    variants = table["variants"]
    problem.check(all(v in ADAPTIVE_VARIANTS for v in variants) and len(set(variants)) == len(variants)
                  and (variants or not table["enabled"]), "adaptive.variants", variants,
                  f"some of {', '.join(map(repr, ADAPTIVE_VARIANTS))}, each once")
    _positive(table, "sat", prefix, problem)
    _at_least(table, "noise", 0, prefix, problem, integer=False)
    _at_least(table, "seed", 0, prefix, problem)


def _arm(table, problem):
    """[arm]: the records are checked when the stages will run; every value always."""
    from .mimo import MIMO_ROUTE

    prefix = "arm"
    if table["enabled"]:
        for key in ("estimation", "validation"):
            path = table[key]
            problem.check(bool(path) and Path(path).is_file(), f"{prefix}.{key}", path,
                          "an existing two-channel record (CSV with t,r1,r2,u1,u2,y1,y2 and its sidecar)")
            problem.check(_two_channel(path), f"{prefix}.{key}", path,
                          "a multi-channel record: a CSV whose header has r1, r2, u1, u2, y1, y2 (this one has one "
                          "channel; a single link goes in a [links.NAME] table)")
    try:
        order_range(table["orders"])
    except ConfigError as exc:
        problem(f"{prefix}.orders", table["orders"], f"LOW:HIGH with 1 <= LOW <= HIGH, e.g. 2:4 ({_first_line(exc)})")
    _choice(table, "route", tuple(MIMO_ROUTE), prefix, problem)
    _choice(table, "integrators", ("diagonal", "none"), prefix, problem)
    _weight(table["w1"], f"{prefix}.w1", problem)
    problem.check(table["w2"] != "cover", f"{prefix}.w2", table["w2"],
                  "a weight 'tau=..,r0=..,rinf=..' or a transfer function (no cover for the arm's decentralized design)")
    _weight(table["w2"], f"{prefix}.w2", problem)
    designs = table["designs"]
    problem.check(bool(designs) and all(d in ARM_DESIGNS for d in designs) and len(set(designs)) == len(designs),
                  f"{prefix}.designs", designs, f"some of {', '.join(map(repr, ARM_DESIGNS))}, each once")
    _positive(table, "dt", prefix, problem)
    _at_least(table, "max_iterations", 1, prefix, problem)
    _at_least(table, "max_order", 1, prefix, problem)
    _at_least(table, "mimo_max_order", 1, prefix, problem)
    if table["omega_check"]:
        from .options import frequency_grid

        try:
            frequency_grid(table["omega_check"], f"{prefix}.omega_check", min_points=10)
        except ConfigError as exc:
            problem(f"{prefix}.omega_check", table["omega_check"],
                    f"\"\" or LOW:HIGH:N with 0 < LOW < HIGH, N >= 10 ({_first_line(exc)})")
    _export({"formats": table["formats"], "name": table["name"], "prewarp": 0.0}, prefix, problem)
    problem.check("json" in [f.strip() for f in table["formats"].split(",")], f"{prefix}.formats", table["formats"],
                  "formats including \"json\" (the trials run the exported JSON controllers)")
    _at_least(table, "iterations", 1, prefix, problem)
    for key in ("quantization", "saturation"):
        _at_least(table, key, 0, prefix, problem, integer=False)
    _at_least(table, "arms", 0, prefix, problem)
    _at_least(table, "seed", 0, prefix, problem)


def _two_channel(path) -> bool:
    from .mimo import is_mimo_record

    return is_mimo_record(path)


def _weight(spec, key, problem, low_pass=False):
    from .options import low_pass as parse_low_pass
    from .options import weight

    if not problem.weights:
        return
    try:
        (parse_low_pass if low_pass else weight)(spec, key)
    except ValueError as exc:   # ConfigError (syntax), ModelError (unstable, improper)
        problem(key, spec, f"a weight: a preset (thesis, unity, high), 'tau=..,r0=..,rinf=..', a transfer function "
                f"such as '1/(0.09s+1)' or a model file ({_first_line(exc)})")


def _first_line(exc) -> str:
    """The cause in one line (a parse error's caret drawing stays with `ilc design`)."""
    return str(exc).splitlines()[0]


_STAGE_CHECKS: dict[str, Callable] = {"identify": _identify, "reduce": _reduce, "design": _design,
                                      "analyze": _analyze, "export": _export, "simulate": _simulate}


def memory_estimate(config: dict[str, Any]) -> list[tuple[str, int]]:
    """Bytes of the largest arrays each stage holds at once, by the key that sizes them.

    Robust ILC keeps the error, input and learned signal of every trial (3 x trials x samples
    doubles) and writing them copies them once; adaptive ILC keeps five two-joint signals and
    the end-effector path per trial (12 x trials x samples doubles), plus the same copy.
    """
    estimates = []
    for name, link in config["links"].items():
        if "simulate" not in link["stages"]:
            continue
        sim = link["simulate"]
        dt = sim.get("dt") or link.get("dt") or 0.004
        samples = _reference_samples(sim, dt)
        estimates.append((f"links.{name}.simulate.iterations", 2 * 3 * 8 * sim["iterations"] * samples))
    ad = config["adaptive"]
    if ad["enabled"]:
        samples = int(20.0 / 0.004) + 1   # `ilc adaptive` defaults: the circle's period at the 4 ms control period
        estimates.append(("adaptive.iterations", 2 * 12 * 8 * ad["iterations"] * samples))
    return estimates


def _memory(config, problem):
    available = _physical_memory() * _MEMORY_FRACTION
    for key, size in memory_estimate(config):
        if size > available:
            value = _lookup(config, key)
            problem(key, value, f"a run that fits in memory: it needs about {size / 2**30:.3g} GiB of arrays, "
                    f"{_MEMORY_FRACTION:.0%} of this machine's memory is {available / 2**30:.3g} GiB")


def _lookup(config, dotted):
    value = config
    for part in dotted.split("."):
        value = value[part]
    return value


def _physical_memory() -> float:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8.0 * 2**30
