"""Typed, path-aware access to a parsed TOML table, for manifest validation.

``Table`` wraps one TOML table (a dict) with its key path (``transitions[2].sigma``) and the
manifest file name. Every getter checks the value's type and range and raises a ``ManifestError``
that names the file, the key path and what was expected. ``finish(valid)`` rejects unknown keys,
suggesting the nearest valid key, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import math
import re
from typing import Any

from pipeline.errors import ConfigError, ManifestError, suggest
from pipeline.limits import over

NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_.-]*$")
NAME_EXPECTED = "a name of letters, digits, '_', '.', '-' starting with a letter"
_MISSING = object()


def describe(value: Any) -> str:
    """``'"abc" (string)'``-style rendering of a TOML value for error messages."""
    kind = {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{text} ({kind})"


class Table:
    """One TOML table being validated. ``path`` is its key path ('' at the top level)."""

    def __init__(self, data: Any, path: str, source: str):
        self.path = path
        self.source = source
        if not isinstance(data, dict):
            raise self.error(f"expected a table, got {describe(data)}")
        self.data = data

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, message: str, key: str | None = None) -> ManifestError:
        field = self.key(key) if key is not None else (self.path or None)
        return ManifestError(message, field=field, source=self.source)

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        """The value of ``name`` unchecked; raises if it is missing and has no default."""
        if name in self.data:
            return self.data[name]
        if default is _MISSING:
            raise self.error("is required but missing", name)
        return default

    def string(self, name: str, default: Any = _MISSING, *, pattern: re.Pattern | None = None,
               expected: str = "a string") -> str:
        value = self.raw(name, default)
        if not isinstance(value, str) or (pattern is not None and not pattern.match(value)):
            raise self.error(f"expected {expected}, got {describe(value)}", name)
        return value

    def name(self, name: str, default: Any = _MISSING) -> str:
        return self.string(name, default, pattern=NAME_RE, expected=NAME_EXPECTED)

    def integer(self, name: str, default: Any = _MISSING, *, minimum: int | None = None,
                maximum: int | None = None, what: str = "") -> int:
        """An integer >= ``minimum``; above ``maximum`` the error names the limit (``what``
        says of what: 'evaluations per run')."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(f"expected an integer{_bound(minimum)}, got {describe(value)}", name)
        if minimum is not None and value < minimum:
            raise self.error(f"expected an integer{_bound(minimum)}, got {value}", name)
        if maximum is not None and value > maximum:
            raise self.error(over(value, maximum, what), name)
        return value

    def number(self, name: str, default: Any = _MISSING, *, positive: bool = False,
               allow_inf: bool = False) -> float:
        return check_number(self.raw(name, default), self, name, positive=positive,
                            allow_inf=allow_inf)

    def numbers(self, name: str, length: int, default: Any = _MISSING) -> tuple[float, ...]:
        value = self.raw(name, default)
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.error(f"expected an array of {length} numbers, got {describe(value)}", name)
        return tuple(check_number(v, self, name) for v in value)

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(f"expected true or false, got {describe(value)}", name)
        return value

    def strings(self, name: str, default: Any = _MISSING, *, names: bool = False,
                nonempty: bool = True) -> tuple[str, ...]:
        value = self.raw(name, default)
        expected = f"an array of {'names' if names else 'strings'}"
        if not isinstance(value, (list, tuple)) or (nonempty and not value):
            raise self.error(f"expected a non-empty {expected[3:]}, got {describe(value)}"
                             if nonempty else f"expected {expected}, got {describe(value)}", name)
        for item in value:
            if not isinstance(item, str) or (names and not NAME_RE.match(item)):
                raise self.error(f"expected {expected}, got element {describe(item)}", name)
        return tuple(value)

    def table(self, name: str, default: Any = _MISSING) -> "Table":
        return Table(self.raw(name, default), self.key(name), self.source)

    def tables(self, name: str) -> list["Table"]:
        """An array of tables (``[[name]]``); missing -> []."""
        value = self.raw(name, [])
        if not isinstance(value, list):
            raise self.error(f"expected an array of tables ([[{name}]]), got {describe(value)}",
                             name)
        return [Table(item, f"{self.key(name)}[{i}]", self.source) for i, item in enumerate(value)]

    def finish(self, valid: tuple[str, ...] | list[str]) -> None:
        """Reject keys outside ``valid``, suggesting the nearest valid one."""
        for key in self.data:
            if key not in valid:
                raise self.error(f"unknown key{suggest(key, list(valid))}; valid keys: "
                                 f"{', '.join(sorted(valid))}", key)


def _bound(minimum: int | None) -> str:
    return "" if minimum is None else f" >= {minimum}"


def check_number(value: Any, table: Table, name: str, *, positive: bool = False,
                 allow_inf: bool = False) -> float:
    """A TOML number (int or float, not bool) as float; 'inf'/'off' strings if ``allow_inf``."""
    if allow_inf and isinstance(value, str) and value.lower() in ("inf", "off"):
        return math.inf
    expected = "a number" + (" > 0" if positive else "") + (" (or \"off\")" if allow_inf else "")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise table.error(f"expected {expected}, got {describe(value)}", name)
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf) or (positive and v <= 0):
        raise table.error(f"expected {expected}, got {value}", name)
    return v


def wrap(t: Table, make):
    """Re-raise a spec constructor's ConfigError with this table's file and key path."""
    try:
        return make()
    except ManifestError:
        raise
    except ConfigError as exc:
        field = (exc.field or "").split(".")[-1] or None
        raise t.error(str(exc).split(": ", 1)[-1], field) from None
