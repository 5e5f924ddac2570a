"""The one reader of TOML configuration tables (scenarios, drive configs): typed getters, strict keys.

A :class:`Table` wraps one TOML table (a mapping) and its dotted path in the document
(``"simulation"``, ``"human.pushes[0]"``, ``""`` for the top level). Its getters read one key
each and check its type and range; :meth:`Table.finish` then rejects every key no getter read,
so a misspelled key is an error instead of a silently ignored value.

Conventions of the files read this way:

* **Units are in the key names**, SI: ``duration_s``, ``control_rate_hz``, ``radius_m``,
  ``stiffness_Nm_per_rad``. Task quantities take the unit of the robot's task
  (:data:`TASK_UNITS`, :meth:`Table.task_key`): ``_m`` / ``_N`` for a Cartesian task,
  ``_rad`` / ``_Nm`` for a joint task; the other unit's key is an error.
* **Every error names the dotted key**: each :class:`~sea_hri.core.errors.ConfigError` raised
  here names the full dotted key (``simulation.duration_s``) in its message and carries it as
  its ``key`` attribute. A missing required key whose table holds a close misspelling of it
  (``duraton_s``) names that key and suggests the right one.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Collection, Iterable, Mapping, Sequence
from typing import Any, Literal, overload

from .errors import ConfigError
from .validation import finite_number, integer, positive

#: Unit suffixes of task quantities: (Cartesian task, joint task).
TASK_UNITS: dict[str, tuple[str, str]] = {
    "length": ("m", "rad"),
    "force": ("N", "Nm"),
    "stiffness": ("N_per_m", "Nm_per_rad"),
    "damping": ("Ns_per_m", "Nms_per_rad"),
}

#: Similarity (:class:`difflib.SequenceMatcher` ratio) from which a key counts as a misspelling
#: of another: one wrong, missing or extra letter in a key of five letters or more, not
#: ``t2_s`` for ``t1_s``.
_CLOSE = 0.8


def _is_real(value: object) -> bool:
    """A TOML number: an int or a float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class Table:
    """A TOML table being read: typed getters that name the dotted key; unknown keys are errors.

    Args:
        doc: The table (any mapping; anything else is a :class:`ConfigError`).
        path: Its dotted path in the document, ``""`` for the top level.

    Attributes:
        doc: The table's keys and values (a copy).
        path: Its dotted path.
        used: The keys read so far (by a getter, or added by the caller); :meth:`finish`
            rejects the others.
    """

    def __init__(self, doc: Any, path: str) -> None:
        if not isinstance(doc, Mapping):
            raise ConfigError(f"{path or 'the document'} must be a table, got {type(doc).__name__}", key=path or None)
        self.doc: dict[str, Any] = dict(doc)
        self.path = path
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        """The dotted key of ``name`` in this table (``"simulation.duration_s"``)."""
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        """Whether the table has the key ``name`` (does not mark it read)."""
        return name in self.doc

    def raw(self, name: str, default: Any = None) -> Any:
        """The value of ``name`` as it is in the file (``default`` if absent), unchecked; marks it read."""
        self.used.add(name)
        return self.doc.get(name, default)

    def _error(self, name: str, message: str) -> ConfigError:
        """A :class:`ConfigError` ``"<dotted key> <message>"`` carrying the dotted key."""
        key = self.key(name)
        return ConfigError(f"{key} {message}", key=key)

    def _missing(self, name: str, hint: str = "") -> ConfigError:
        """The error of a missing required key; names a close misspelling the table has instead."""
        message = f"is required{hint}"
        unread = sorted(set(self.doc) - self.used - {name})
        close = difflib.get_close_matches(name, unread, n=1, cutoff=_CLOSE)
        if close:
            message += f"; the table has the unknown key {self.key(close[0])}: did you mean {name!r}?"
        return self._error(name, message)

    @overload
    def number(
        self,
        name: str,
        default: float,
        *,
        required: bool = ...,
        minimum: float | None = ...,
        strict_min: bool = ...,
        allow_inf: bool = ...,
    ) -> float: ...
    @overload
    def number(
        self,
        name: str,
        default: None = ...,
        *,
        required: Literal[True],
        minimum: float | None = ...,
        strict_min: bool = ...,
        allow_inf: bool = ...,
    ) -> float: ...
    @overload
    def number(
        self,
        name: str,
        default: float | None = ...,
        *,
        required: bool = ...,
        minimum: float | None = ...,
        strict_min: bool = ...,
        allow_inf: bool = ...,
    ) -> float | None: ...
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
        """The real number at ``name`` as a float (``default`` if absent); marks it read.

        Args:
            name: The key.
            default: Value when the key is absent (returned as given).
            required: The key must be present.
            minimum: Smallest value allowed (in the key's unit).
            strict_min: The value must be greater than ``minimum``, not equal to it.
            allow_inf: Accept ``inf`` (and ``-inf`` where ``minimum`` allows it); NaN never.

        Raises:
            ConfigError: absent though required, not a number, NaN, infinite (unless
                ``allow_inf``) or below ``minimum``; names the dotted key.
        """
        self.used.add(name)
        if name not in self.doc:
            if required:
                raise self._missing(name)
            return default
        value = self.doc[name]
        if not _is_real(value):
            raise self._error(name, f"must be a number, got {value!r}")
        key = self.key(name)
        if minimum == 0.0:
            return positive(key, value, allow_zero=not strict_min, allow_inf=allow_inf, key=key)
        if not allow_inf:
            value = finite_number(key, value, key=key)
        if math.isnan(value):
            raise self._error(name, f"must be a number (inf allowed), got {value!r}")
        value = float(value)
        if minimum is not None and (value <= minimum if strict_min else value < minimum):
            raise self._error(name, f"must be {'>' if strict_min else '>='} {minimum:g}, got {value!r}")
        return value

    def integer(self, name: str, default: int, *, minimum: int = 0) -> int:
        """The integer at ``name`` (``default`` if absent), ``>= minimum``; marks it read.

        Raises:
            ConfigError: not an integer (a float or a bool is not) or below ``minimum``.
        """
        self.used.add(name)
        return integer(self.key(name), self.doc.get(name, default), minimum, key=self.key(name))

    @overload
    def string(
        self, name: str, default: str, *, required: bool = ..., choices: Collection[str] | None = ...
    ) -> str: ...
    @overload
    def string(
        self, name: str, default: None = ..., *, required: Literal[True], choices: Collection[str] | None = ...
    ) -> str: ...
    @overload
    def string(
        self, name: str, default: str | None = ..., *, required: bool = ..., choices: Collection[str] | None = ...
    ) -> str | None: ...
    def string(
        self, name: str, default: str | None = None, *, required: bool = False, choices: Collection[str] | None = None
    ) -> str | None:
        """The non-empty string at ``name`` (``default`` if absent); marks it read.

        Args:
            name: The key.
            default: Value when the key is absent (returned as given, not checked).
            required: The key must be present.
            choices: The values allowed (``None``: any).

        Raises:
            ConfigError: absent though required, not a non-empty string, or not one of ``choices``.
        """
        self.used.add(name)
        if name not in self.doc:
            if required:
                raise self._missing(name, f" (one of {list(choices)})" if choices else "")
            return default
        value = self.doc[name]
        if not isinstance(value, str) or not value:
            raise self._error(name, f"must be a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            key = self.key(name)
            raise ConfigError(f"{key} = {value!r} is unknown; known: {list(choices)}", key=key)
        return value

    def boolean(self, name: str, default: bool) -> bool:
        """The boolean at ``name`` (``default`` if absent); marks it read.

        Raises:
            ConfigError: not ``true`` or ``false``.
        """
        self.used.add(name)
        value = self.doc.get(name, default)
        if not isinstance(value, bool):
            raise self._error(name, f"must be true or false, got {value!r}")
        return value

    @overload
    def vector(
        self,
        name: str,
        default: Sequence[float],
        *,
        required: bool = ...,
        size: int | None = ...,
        allow_scalar: bool = ...,
    ) -> tuple[float, ...]: ...
    @overload
    def vector(
        self,
        name: str,
        default: None = ...,
        *,
        required: Literal[True],
        size: int | None = ...,
        allow_scalar: bool = ...,
    ) -> tuple[float, ...]: ...
    @overload
    def vector(
        self,
        name: str,
        default: Sequence[float] | None = ...,
        *,
        required: bool = ...,
        size: int | None = ...,
        allow_scalar: bool = ...,
    ) -> tuple[float, ...] | None: ...
    def vector(
        self,
        name: str,
        default: Sequence[float] | None = None,
        *,
        required: bool = False,
        size: int | None = None,
        allow_scalar: bool = False,
    ) -> tuple[float, ...] | None:
        """The non-empty list of finite numbers at ``name`` as floats (``default`` if absent); marks it read.

        Args:
            name: The key.
            default: Value when the key is absent (returned as a tuple, not checked).
            required: The key must be present.
            size: Number of entries required (with ``allow_scalar``, one entry is accepted too).
            allow_scalar: Accept a single number, returned as a 1-tuple (not repeated to ``size``).

        Raises:
            ConfigError: absent though required, not a list of finite numbers (with
                ``allow_scalar``: not a finite number either), or of the wrong length.
        """
        self.used.add(name)
        if name not in self.doc:
            if required:
                raise self._missing(name)
            return None if default is None else tuple(default)
        value = self.doc[name]
        if allow_scalar and _is_real(value):
            if not math.isfinite(value):
                raise self._error(name, f"must be a finite number or a list of finite numbers, got {value!r}")
            value = [value]
        if (
            not isinstance(value, (list, tuple))
            or not value
            or not all(_is_real(v) and math.isfinite(v) for v in value)
        ):
            expected = "a finite number or a list of finite numbers" if allow_scalar else "a list of finite numbers"
            raise self._error(name, f"must be {expected}, got {value!r}")
        if size is not None and len(value) != size and not (allow_scalar and len(value) == 1):
            raise self._error(name, f"must have {size} entries, got {len(value)}")
        return tuple(float(v) for v in value)

    def table(self, name: str) -> Table:
        """The sub-table at ``name`` (an empty one if absent); marks it read.

        Raises:
            ConfigError: the value is not a table.
        """
        self.used.add(name)
        return Table(self.doc.get(name, {}), self.key(name))

    def task_key(self, base: str, quantity: str, task_kind: str) -> str:
        """The key ``base_<unit>`` for the task's unit; the other unit's key is an error.

        Args:
            base: Key without its unit (``"radius"``).
            quantity: A key of :data:`TASK_UNITS` (``"length"``, ``"force"``, ...).
            task_kind: The robot's task kind (``"joint"`` or a Cartesian kind).
        """
        cart, joint = TASK_UNITS[quantity]
        right, wrong = (joint, cart) if task_kind == "joint" else (cart, joint)
        if f"{base}_{wrong}" in self.doc:
            key = self.key(f"{base}_{wrong}")
            raise ConfigError(
                f"{key}: the robot's task is {task_kind!r}, whose {quantity} unit is "
                f"{right!r}: use {self.key(f'{base}_{right}')}",
                key=key,
            )
        return f"{base}_{right}"

    def finish(self) -> None:
        """Check that every key of the table was read.

        Raises:
            ConfigError: unknown keys; names them (``key``: the first), with the close known
                key of each misspelling.
        """
        unknown = sorted(set(self.doc) - self.used)
        if unknown:
            where = self.path or "the top level"
            hints = "".join(_did_you_mean(k, self.used) for k in unknown)
            raise ConfigError(
                f"unknown key(s) {', '.join(self.key(k) for k in unknown)} in {where}{hints}; "
                f"known: {sorted(self.used)}",
                key=self.key(unknown[0]),
            )


def _did_you_mean(name: str, known: Iterable[str]) -> str:
    """``" (duraton_s: did you mean duration_s?)"`` if ``name`` is close to a known key, else ``""``."""
    close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=_CLOSE)
    return f" ({name}: did you mean {close[0]}?)" if close else ""
