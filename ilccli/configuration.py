"""The pipeline's configuration: documented TOML, merged onto the shipped defaults, then checked.

``default.toml`` (beside this module) holds every key with its default and a comment saying
what it does; ``cases/*.toml`` are whole cases written in those keys (``cases/thesis.toml`` is
the bundled thesis case that ``ilc run`` runs without arguments). A user's file overrides any
subset. Loading goes in three steps:

1. merge: every key and type is checked against the defaults (an unknown key is an error with
   a "did you mean" suggestion; a wrong type names file, key, value and the expected type);
   ``links`` and ``simulate.w1`` are tables whose keys the user names;
2. links: each ``[links.NAME]`` table is completed from ``[link]`` and the stage tables, so a
   link carries every setting it runs with (``config["links"]["elbow"]["design"]["w1"]``);
3. paths: file names are resolved against the directory of the file that names them
   (``ilcdata:NAME`` is a bundled file).

Ranges, choices and the memory a run needs are checked by :mod:`ilccli.schema`.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import sys
from copy import deepcopy
from importlib import resources
from pathlib import Path
from typing import Any

from ilcbase.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["default_text", "default_config", "case_names", "case_text", "load_config", "check_weights_once",
           "merge_config",
           "LINK_STAGES", "STAGE_TABLES", "OPTIONAL", "BUNDLED_PREFIX"]

# Stages run per link, in pipeline order, and the stage tables a link may override.
LINK_STAGES = ("identify", "reduce", "design", "analyze", "export", "simulate")
STAGE_TABLES = ("identify", "reduce", "design", "analyze", "export", "simulate")
# Keys written as "# key = value" in default.toml: absent unless set; their type.
OPTIONAL = {"link.dt": float, "export.dt": float, "simulate.dt": float}
# Tables whose keys the user names (each value checked like the example's values).
_FREE = {"links": dict, "simulate.w1": str}
# Keys of earlier versions, with what replaced them.
_REPLACED = {
    "case.links": "links are tables now: [links.NAME] with estimation and validation records "
                  "(see `ilc config --dump`; the thesis case: `ilc config --dump thesis`)",
    "identify.variant": "name the records of each link: [links.NAME] estimation = ..., validation = ...",
    "simulate.links": "list \"simulate\" in case.stages or in a link's stages",
    # one name per concept (issue 11): "omega" is a frequency grid everywhere
    "simulate.omega": "renamed 'simulate.frequency' (the sine reference's frequency in rad/s); omega names "
                      "frequency grids",
    "design.check": "renamed 'design.omega_check' (the dense frequency grid LOW:HIGH:N of the reported peaks, "
                    "`ilc design --omega-check`)",
}
BUNDLED_PREFIX = "ilcdata:"
_PATH_KEYS = ("estimation", "validation", "truth")


def default_text() -> str:
    """The shipped default configuration, comments included (what ``ilc config --dump`` prints)."""
    return resources.files(__package__).joinpath("default.toml").read_text(encoding="utf-8")


def default_config() -> dict[str, Any]:
    return tomllib.loads(default_text())


def case_names() -> list[str]:
    """Names of the cases shipped with the toolkit (``ilc run NAME``)."""
    root = resources.files(__package__).joinpath("cases")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def case_text(name: str) -> str:
    """The TOML of a shipped case, e.g. ``case_text("thesis")``."""
    if name not in case_names():
        raise ConfigError(f"case '{name}': not a bundled case; bundled: {', '.join(case_names())} "
                          "(or give a configuration file, e.g. my.toml)")
    return resources.files(__package__).joinpath("cases", f"{name}.toml").read_text(encoding="utf-8")


def load_config(source: str | Path | None = None, *, weights: bool = True) -> dict[str, Any]:
    """The checked configuration of a file, of a bundled case (by name), or of the thesis case (None).

    The result has ``source`` (where it came from) beside the tables. ``weights=False``: every
    check but the weights' (see :func:`check_weights_once`).
    """
    from .schema import check_config

    text, where, base = _source(source)
    try:
        user = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML ({exc})") from exc
    config = merge_config(default_config(), user, where=where)
    config["links"] = {name: _link(config, name, table, where) for name, table in config["links"].items()}
    _resolve_paths(config, base)
    for link in config["links"].values():
        _record_dt(link)
    check_config(config, where, weights=weights)
    config["source"] = where
    return config


def check_weights_once(config: dict[str, Any], case_dir: Path) -> None:
    """Check the weights of a configuration loaded with ``weights=False``, unless ``case_dir``
    holds the mark that this configuration passed the checks with this code.

    The mark (``.checked-config``, the SHA-256 of the configuration and of the toolkit's code)
    is written after the checks pass; a cached rerun then starts without python-control.
    """
    from ilcbase.artifacts import atomic_write, jsonable
    from ilcbase.locks import case_lock

    from .pipeline import code_fingerprint
    from .schema import check_config

    text = json.dumps(jsonable(config), sort_keys=True) + code_fingerprint()
    digest = hashlib.sha256(text.encode()).hexdigest()
    mark = Path(case_dir) / ".checked-config"
    if mark.is_file() and mark.read_text(encoding="utf-8").strip() == digest:
        return
    check_config(config, config["source"])
    mark.parent.mkdir(parents=True, exist_ok=True)   # once the checks passed
    with case_lock(mark.parent), atomic_write(mark) as handle:   # not into a directory another run holds
        handle.write(digest + "\n")


def _source(source) -> tuple[str, str, Path]:
    """(TOML text, how errors name it, the directory its paths are relative to)."""
    if source is None:
        source = "thesis"
    path = Path(source)
    if not path.suffix and not path.exists() and str(source) in case_names():
        cases = Path(str(resources.files(__package__).joinpath("cases")))
        return case_text(str(source)), f"case '{source}'", cases
    if not path.is_file():
        hint = "" if path.suffix else f" (bundled cases: {', '.join(case_names())})"
        raise ConfigError(f"configuration '{path}': file not found{hint}")
    return path.read_text(encoding="utf-8"), f"configuration '{path}'", path.resolve().parent


def merge_config(defaults: dict[str, Any], user: dict[str, Any], where: str = "configuration") -> dict[str, Any]:
    """Return ``defaults`` updated by ``user``, checking every key and type against ``defaults``."""
    merged = deepcopy(defaults)
    _merge_into(merged, user, where, prefix="")
    return merged


def _merge_into(target: dict[str, Any], user: dict[str, Any], where: str, prefix: str) -> None:
    for key, value in user.items():
        dotted = f"{prefix}{key}"
        if dotted in _FREE:
            target[key] = _free_table(value, _FREE[dotted], where, dotted)
            continue
        if key not in target:
            if dotted in OPTIONAL:
                target[key] = _optional(value, OPTIONAL[dotted], where, dotted)
                continue
            replaced = _REPLACED.get(dotted) or _REPLACED.get(_stage_key(dotted))
            if replaced:
                raise ConfigError(f"{where}: '{dotted}' = {value!r} is no longer a key; {replaced}")
            raise ConfigError(f"{where}: unknown key '{dotted}'{_suggestion(key, target, prefix)}")
        expected = target[key]
        if isinstance(expected, dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{where}: '{dotted}' must be a table, got {value!r}")
            _merge_into(expected, value, where, prefix=f"{dotted}.")
            continue
        target[key] = _checked(value, expected, where, dotted)


def _stage_key(dotted: str) -> str:
    """'links.NAME.simulate.omega' -> 'simulate.omega': a link's stage table has the stage's keys."""
    parts = dotted.split(".")
    return ".".join(parts[2:]) if len(parts) > 3 and parts[0] == "links" else dotted


def _free_table(value: Any, kind: type, where: str, dotted: str) -> dict[str, Any]:
    """A table whose keys the user names; it replaces the default table as a whole."""
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: '{dotted}' must be a table (name = value), got {value!r}")
    for name, item in value.items():
        if not isinstance(item, kind):
            what = "a table" if kind is dict else "a string"
            raise ConfigError(f"{where}: '{dotted}.{name}' = {item!r}; expected {what}")
    return dict(value)


def _optional(value: Any, kind: type, where: str, dotted: str) -> Any:
    if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    raise ConfigError(f"{where}: '{dotted}' = {value!r}; expected {_describe(kind())}")


def _link(config: dict[str, Any], name: str, table: dict[str, Any], where: str) -> dict[str, Any]:
    """One link's full settings: [link] and the stage tables, overridden by [links.NAME]."""
    prefix = f"links.{name}."
    link = deepcopy(config["link"])
    link.update({stage: deepcopy(config[stage]) for stage in STAGE_TABLES})
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if key in STAGE_TABLES:
            if not isinstance(value, dict):
                raise ConfigError(f"{where}: '{dotted}' must be a table of [{key}] settings, got {value!r}")
            _merge_into(link[key], value, where, prefix=f"{dotted}.")
        elif key in link:
            link[key] = _checked(value, link[key], where, dotted)
        elif f"link.{key}" in OPTIONAL:
            link[key] = _optional(value, OPTIONAL[f"link.{key}"], where, dotted)
        else:
            known = {**link, **{k.split(".")[1]: None for k in OPTIONAL if k.startswith("link.")}}
            raise ConfigError(f"{where}: unknown key '{dotted}'{_suggestion(key, known, prefix)}")
    if not link["stages"]:
        link["stages"] = list(config["case"]["stages"])
    return link


def _resolve_paths(config: dict[str, Any], base: Path) -> None:
    """File names become absolute paths (relative ones against ``base``); ``ilcdata:NAME`` a bundled file."""
    for link in config["links"].values():
        for key in _PATH_KEYS:
            link[key] = resolve_path(link[key], base)
        if _is_file_spec(link["controller"]):
            link["controller"] = resolve_path(link["controller"], base)
        _resolve_stage_paths(link, base)
    _resolve_stage_paths(config, base)
    arm = config["arm"]
    for key in ("estimation", "validation"):
        arm[key] = resolve_path(arm[key], base)
    for key in ("w1", "w2"):
        arm[key] = _spec(arm[key], base)


def _resolve_stage_paths(tables: dict[str, Any], base: Path) -> None:
    design, sim = tables["design"], tables["simulate"]
    for key in ("w1", "w2", "cover_minimum"):
        design[key] = _spec(design[key], base)
    sim["w1"] = {k: _spec(v, base) for k, v in sim["w1"].items()}
    sim["filter"], sim["reference"] = _spec(sim["filter"], base), resolve_path(sim["reference"], base)


def _record_dt(link: dict[str, Any]) -> None:
    """A link without ``dt`` gets its estimation record's sample time (sidecar or t column)."""
    if "dt" in link or not link["estimation"] or not Path(link["estimation"]).is_file():
        return
    sidecar = Path(link["estimation"]).with_suffix(".json")
    if Path(link["estimation"]).suffix.lower() == ".csv" and sidecar.is_file():
        # a CSV record's dt is its sidecar's when it states one (sysid.read_record's rule):
        # read that, not the whole record (which the identify stage reads and checks)
        try:
            dt = json.loads(sidecar.read_text(encoding="utf-8")).get("dt")
        except (ValueError, AttributeError, OSError):
            dt = None
        if isinstance(dt, (int, float)) and not isinstance(dt, bool) and 0 < dt < float("inf"):
            link["dt"] = float(dt)
            return
    from sysid import read_record

    variables = dict(item.split("=", 1) for item in link["variables"].split(",") if "=" in item)
    record = read_record(link["estimation"], variables={k.strip(): v.strip() for k, v in variables.items()})
    link["dt"] = float(record.dt)


def resolve_path(text: str, base: Path) -> str:
    """A path as written in a configuration, made absolute ("" stays "")."""
    if not text:
        return text
    if text.startswith(BUNDLED_PREFIX):
        import ilcdata

        return str(ilcdata.path(text[len(BUNDLED_PREFIX):]))
    path = Path(text).expanduser()
    return str(path if path.is_absolute() else (base / path).resolve())


def _is_file_spec(text: str) -> bool:
    return text.startswith(BUNDLED_PREFIX) or text.endswith((".json", ".mat"))


def _spec(text: str, base: Path) -> str:
    """A weight or filter: a model file is resolved, any other text (a TF, a preset) kept."""
    return resolve_path(text, base) if _is_file_spec(text) else text


def _checked(value: Any, expected: Any, where: str, dotted: str) -> Any:
    if isinstance(expected, bool) or isinstance(value, bool):
        ok = isinstance(value, bool) and isinstance(expected, bool)
    elif isinstance(expected, float):
        ok = isinstance(value, (int, float))
        value = float(value) if ok else value
    elif isinstance(expected, list):
        ok = isinstance(value, list) and all(
            _same_kind(item, expected[0]) for item in value
        ) if expected else isinstance(value, list)
    else:
        ok = isinstance(value, type(expected))
    if not ok:
        raise ConfigError(
            f"{where}: '{dotted}' = {value!r}; expected {_describe(expected)} like the default {expected!r}"
        )
    return value


def _same_kind(item: Any, example: Any) -> bool:
    if isinstance(example, float):
        return isinstance(item, (int, float)) and not isinstance(item, bool)
    return isinstance(item, type(example)) and isinstance(item, bool) == isinstance(example, bool)


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return "true or false"
    if isinstance(value, list):
        return f"a list of {_PLURAL.get(type(value[0]), 'values')}" if value else "a list"
    return {int: "an integer", float: "a number", str: "a string"}.get(type(value), type(value).__name__)


_PLURAL = {bool: "booleans", int: "integers", float: "numbers", str: "strings"}


def _suggestion(key: str, table: dict[str, Any], prefix: str) -> str:
    close = difflib.get_close_matches(key, list(table), n=1, cutoff=0.6)
    if close:
        return f"; did you mean '{prefix}{close[0]}'?"
    return f"; known keys here: {', '.join(prefix + k for k in table)}"
