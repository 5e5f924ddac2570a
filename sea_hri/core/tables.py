"""Reading TOML tables: typed getters that name the dotted key; unknown keys are errors."""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from ..core.errors import ConfigError

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass


#: Unit suffixes of task quantities: (Cartesian task, joint task).
TASK_UNITS: dict[str, tuple[str, str]] = {
    "length": ("m", "rad"),
    "force": ("N", "Nm"),
    "stiffness": ("N_per_m", "Nm_per_rad"),
    "damping": ("Ns_per_m", "Nms_per_rad"),
}


class Table:
    """A TOML table being read: typed getters that name the dotted key; unknown keys are errors."""

    def __init__(self, doc: Any, path: str) -> None:
        if not isinstance(doc, Mapping):
            raise ConfigError(f"{path or 'scenario'} must be a table, got {type(doc).__name__}")
        self.doc = dict(doc)
        self.path = path
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        return name in self.doc

    def raw(self, name: str, default: Any = None) -> Any:
        self.used.add(name)
        return self.doc.get(name, default)

    def number(
        self,
        name: str,
        default: float | None = None,
        *,
        required: bool = False,
        minimum: float | None = None,
        strict_min: bool = False,
        allow_inf: bool = False,
    ) -> float | None:
        self.used.add(name)
        if name not in self.doc:
            if required:
                raise ConfigError(f"{self.key(name)} is required")
            return default
        value = self.doc[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            raise ConfigError(f"{self.key(name)} must be a number, got {value!r}")
        value = float(value)
        if math.isinf(value) and not allow_inf:
            raise ConfigError(f"{self.key(name)} must be finite, got {value!r}")
        if minimum is not None and (value <= minimum if strict_min else value < minimum):
            raise ConfigError(f"{self.key(name)} must be {'>' if strict_min else '>='} {minimum:g}, got {value!r}")
        return value

    def integer(self, name: str, default: int, *, minimum: int = 0) -> int:
        self.used.add(name)
        value = self.doc.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ConfigError(f"{self.key(name)} must be an integer >= {minimum}, got {value!r}")
        return value

    def string(
        self, name: str, default: str | None = None, *, required: bool = False, choices: Sequence[str] | None = None
    ) -> str | None:
        self.used.add(name)
        if name not in self.doc:
            if required:
                hint = f" (one of {list(choices)})" if choices else ""
                raise ConfigError(f"{self.key(name)} is required{hint}")
            return default
        value = self.doc[name]
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{self.key(name)} must be a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            raise ConfigError(f"{self.key(name)} = {value!r} is unknown; known: {list(choices)}")
        return value

    def boolean(self, name: str, default: bool) -> bool:
        self.used.add(name)
        value = self.doc.get(name, default)
        if not isinstance(value, bool):
            raise ConfigError(f"{self.key(name)} must be true or false, got {value!r}")
        return value

    def vector(
        self,
        name: str,
        default: Sequence[float] | None = None,
        *,
        required: bool = False,
        size: int | None = None,
        allow_scalar: bool = False,
    ) -> tuple[float, ...] | None:
        self.used.add(name)
        if name not in self.doc:
            if required:
                raise ConfigError(f"{self.key(name)} is required")
            return None if default is None else tuple(default)
        value = self.doc[name]
        if allow_scalar and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value]
        if (
            not isinstance(value, (list, tuple))
            or not value
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value)
        ):
            raise ConfigError(f"{self.key(name)} must be a list of finite numbers, got {value!r}")
        if size is not None and len(value) != size and not (allow_scalar and len(value) == 1):
            raise ConfigError(f"{self.key(name)} must have {size} entries, got {len(value)}")
        return tuple(float(v) for v in value)

    def table(self, name: str) -> Table:
        self.used.add(name)
        return Table(self.doc.get(name, {}), self.key(name))

    def task_key(self, base: str, quantity: str, task_kind: str) -> str:
        """The key ``base_<unit>`` for the task's unit; the other unit's key is an error."""
        cart, joint = TASK_UNITS[quantity]
        right, wrong = (joint, cart) if task_kind == "joint" else (cart, joint)
        if f"{base}_{wrong}" in self.doc:
            raise ConfigError(
                f"{self.key(f'{base}_{wrong}')}: the robot's task is {task_kind!r}, whose {quantity} unit is "
                f"{right!r}: use {self.key(f'{base}_{right}')}"
            )
        return f"{base}_{right}"

    def finish(self) -> None:
        unknown = sorted(set(self.doc) - self.used)
        if unknown:
            where = self.path or "the top level"
            raise ConfigError(
                f"unknown key(s) {', '.join(self.key(k) for k in unknown)} in {where}; known: {sorted(self.used)}"
            )
