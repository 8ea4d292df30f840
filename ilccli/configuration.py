"""The pipeline's configuration: a documented TOML file shipped with the package.

``default.toml`` (beside this module) holds every key with its default and a comment saying
what it does. A user's file overrides any subset; a key the defaults do not have is an error
with a "did you mean" suggestion, and a value of the wrong type is an error naming file,
key, value and the expected type.
"""

from __future__ import annotations

import difflib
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

__all__ = ["default_text", "default_config", "load_config", "merge_config"]


def default_text() -> str:
    """The shipped default configuration, comments included (what ``ilc config --dump`` prints)."""
    return resources.files(__package__).joinpath("default.toml").read_text(encoding="utf-8")


def default_config() -> dict[str, Any]:
    return tomllib.loads(default_text())


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """Defaults overridden by the TOML file at ``path`` (defaults alone when ``path`` is None)."""
    defaults = default_config()
    if path is None:
        return defaults
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"configuration '{path}': file not found")
    try:
        user = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"configuration '{path}': not valid TOML ({exc})") from exc
    return merge_config(defaults, user, where=f"configuration '{path}'")


def merge_config(defaults: dict[str, Any], user: dict[str, Any], where: str = "configuration") -> dict[str, Any]:
    """Return ``defaults`` updated by ``user``, checking every key and type against ``defaults``."""
    merged = deepcopy(defaults)
    _merge_into(merged, user, where, prefix="")
    return merged


def _merge_into(target: dict[str, Any], user: dict[str, Any], where: str, prefix: str) -> None:
    for key, value in user.items():
        dotted = f"{prefix}{key}"
        if key not in target:
            raise ConfigError(f"{where}: unknown key '{dotted}'{_suggestion(key, target, prefix)}")
        expected = target[key]
        if isinstance(expected, dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{where}: '{dotted}' must be a table, got {value!r}")
            _merge_into(expected, value, where, prefix=f"{dotted}.")
            continue
        target[key] = _checked(value, expected, where, dotted)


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
