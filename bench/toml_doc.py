"""TOML documents the bench reads (plans, table profiles): parsed, with the failures tomllib
lets through turned into one error that says where, and integers bounded to TOML's own range.

The callers turn `TomlDocError` into their own `file:line: key: reason` errors.
"""

from __future__ import annotations

import re
import tomllib
from typing import Any

_INT64 = range(-(2**63), 2**63)


class TomlDocError(ValueError):
    """A document that does not parse: `line` if tomllib said one, `key`, `reason`."""

    def __init__(self, line: int | None, key: str, reason: str) -> None:
        super().__init__(reason)
        self.line, self.key, self.reason = line, key, reason


def parse_toml(text: str) -> dict[str, Any]:
    """The document as a dict. TomlDocError (key "toml") for bad syntax, nesting too deep, or an
    integer of over 4300 digits; key = the dotted path of an integer outside TOML's 64-bit
    range (tomllib takes any size, and 10**400 would overflow a float later), line None."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise TomlDocError(int(m.group(1)) if m else None, "toml", str(exc)) from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise TomlDocError(None, "toml", "arrays or tables nested too deeply") from None
    except ValueError as exc:  # tomllib lets int() refuse an integer of over 4300 digits
        raise TomlDocError(None, "toml", str(exc)) from None
    big = _big_int(data)
    if big is not None:
        raise TomlDocError(None, big, "integer out of TOML's 64-bit range")
    return data


def leaf_key(dotted: str) -> str:
    """The last key of a dotted path, list indices dropped: "cases[0].limits.x[2]" → "x"."""
    return re.sub(r"(\[\d+\])+$", "", dotted).rsplit(".", 1)[-1]


def _big_int(value: Any, key: str = "") -> str | None:
    """The dotted key of the first integer outside TOML's 64-bit range in `value`, or None."""
    if isinstance(value, int) and not isinstance(value, bool):
        return key if value not in _INT64 else None
    if isinstance(value, dict):
        items = [(f"{key}.{k}" if key else str(k), v) for k, v in value.items()]
    elif isinstance(value, list):
        items = [(f"{key}[{i}]", v) for i, v in enumerate(value)]
    else:
        return None
    return next((found for k, v in items if (found := _big_int(v, k)) is not None), None)
