"""The sweep file: a base scenario, a grid of axes, seeded random samples and fixed overrides by dotted key.

A sweep is a family of runs of one scenario, each a *point*: the base scenario's TOML document with
overrides applied at dotted scenario keys (``"controller.gains.beta_per_s"``, ``"estimates.psi_q_fraction"``,
``"robot.sea.defaults.link_damping_Nms_per_rad"``, ...; the keys of :mod:`sea_hri.scenario.schema`)::

    name = "demo"                            # optional, default: the file name
    base = "../scenarios/paper_fig6.toml"    # relative to the sweep file (else to the working directory),
                                             # absolute, or the name of a shipped scenario
    [axes]                                   # the grid: every combination, in file order
    "controller.gains.beta_per_s" = [100.0, 150.0]
    # a compound axis: keys joined by "+", one array of values per combination (not crossed)
    "estimates.psi_q_fraction + estimates.psi_q_wrong" = [[0.5, "all"], [1.5, "gravity"]]
    [set]                                    # fixed overrides for every point
    "simulation.duration_s" = 3.0
    [sample]                                 # optional: n random points per grid point, reproducible
    n = 8
    seed = 1
    [sample.uniform]                         # key = [low, high]
    "controller.gains.K_e_Nm_per_rad" = [40.0, 160.0]
    [sample.log_uniform]                     # key = [low, high], both > 0: uniform in log(value)
    "controller.gains.L_o" = [1.0, 100.0]
    [sample.choice]                          # key = [value, ...], each equally likely
    "estimates.K_fraction" = [0.9, 1.0, 1.1]

The points are the product of the axes (the last axis varying fastest) times the ``n`` samples; the
samples are drawn from ``numpy.random.default_rng(seed)``, per point in key order, so a sweep file always
gives the same points. A key may appear in one of ``[axes]``, ``[set]``, ``[sample.*]`` only. Each point has
a stable :attr:`Point.point_id` (a hash of the base file's text and the point's overrides): a rerun into the
same directory resumes by it.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ConfigError
from ..scenario import Scenario, parse_scenario, resolve_scenario_path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Top-level keys of a sweep file.
SWEEP_KEYS = ("name", "description", "base", "axes", "set", "sample")
#: Distributions of ``[sample]``.
DISTRIBUTIONS = ("uniform", "log_uniform", "choice")


@dataclass(frozen=True)
class Axis:
    """One axis of the grid: one or more dotted keys and the values they take together.

    Attributes:
        keys: The dotted scenario keys (one, or several for a compound axis).
        values: One tuple per grid position, a value per key.
    """

    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]

    @property
    def name(self) -> str:
        """The axis as written in the file (``"a + b"`` for a compound axis)."""
        return " + ".join(self.keys)


@dataclass(frozen=True)
class Sampled:
    """A key drawn at random in each sample: ``uniform`` / ``log_uniform`` on ``[low, high]``, or ``choice``."""

    key: str
    distribution: str
    values: tuple[Any, ...]

    def draw(self, rng: np.random.Generator) -> Any:
        """One value."""
        if self.distribution == "uniform":
            return float(rng.uniform(self.values[0], self.values[1]))
        if self.distribution == "log_uniform":
            return float(math.exp(rng.uniform(math.log(self.values[0]), math.log(self.values[1]))))
        return self.values[int(rng.integers(len(self.values)))]


@dataclass(frozen=True)
class Point:
    """One run of a sweep.

    Attributes:
        index: Position in the sweep (0-based).
        point_id: Stable identity (16 hex digits) of the base text and the overrides.
        overrides: ``{dotted key: value}`` applied to the base document (``[set]``, axes, samples).
        inputs: The varying part of ``overrides`` (axes and samples), the columns of the results.
    """

    index: int
    point_id: str
    overrides: Mapping[str, Any]
    inputs: Mapping[str, Any]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file (see the module doc).

    Attributes:
        name: The sweep's name.
        description: Free text.
        base_path: The base scenario file.
        base_doc: Its TOML document.
        base_sha: SHA-256 of its text (hex).
        axes: The grid's axes, in file order.
        fixed: ``[set]`` as ``((key, value), ...)``.
        sampled: The ``[sample.*]`` keys.
        n_samples: ``[sample] n`` (1 without ``[sample]``).
        seed: ``[sample] seed``.
        path: The sweep file (``None`` if made in code).
    """

    name: str
    base_path: Path
    base_doc: Mapping[str, Any]
    base_sha: str
    axes: tuple[Axis, ...] = ()
    fixed: tuple[tuple[str, Any], ...] = ()
    sampled: tuple[Sampled, ...] = ()
    n_samples: int = 1
    seed: int = 0
    description: str = ""
    path: Path | None = None

    @property
    def input_keys(self) -> list[str]:
        """The keys that vary over the sweep (axes, then samples), in file order."""
        return [k for a in self.axes for k in a.keys] + [s.key for s in self.sampled]

    def points(self) -> list[Point]:
        """Every point, in order (the product of the axes, times the samples)."""
        rng = np.random.default_rng(self.seed)
        fixed = dict(self.fixed)
        out: list[Point] = []
        for combo in itertools.product(*(a.values for a in self.axes)):
            grid = {k: v for a, vals in zip(self.axes, combo) for k, v in zip(a.keys, vals)}
            for _ in range(self.n_samples if self.sampled else 1):
                inputs = dict(grid)
                inputs.update({s.key: s.draw(rng) for s in self.sampled})
                overrides = {**fixed, **inputs}
                out.append(Point(len(out), point_id(self.base_sha, overrides), overrides, inputs))
        return out

    def scenario(self, overrides: Mapping[str, Any]) -> Scenario:
        """The validated scenario of a point (:func:`apply_overrides` on the base, then parsed).

        Raises:
            ConfigError: a key names no table, or the scenario is invalid (names the key).
        """
        return scenario_of(self.base_doc, self.base_path, overrides)


def point_id(base_sha: str, overrides: Mapping[str, Any]) -> str:
    """16 hex digits of SHA-256 over the base text's hash and the overrides (as sorted JSON)."""
    text = json.dumps({"base": base_sha, "overrides": dict(overrides)}, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def apply_overrides(doc: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of the TOML document ``doc`` with ``value`` set at each dotted ``key`` (tables created).

    Raises:
        ConfigError: a part of a key is a value, not a table (names the key).
    """
    out = copy.deepcopy(dict(doc))
    for key, value in overrides.items():
        parts = key.split(".")
        table: dict[str, Any] = out
        for i, part in enumerate(parts[:-1]):
            child = table.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(parts[: i + 1])
                raise ConfigError(f"sweep key {key!r}: {where} is a value in the scenario, not a table", key=key)
            table = child
        table[parts[-1]] = copy.deepcopy(value)
    return out


def scenario_of(base_doc: Mapping[str, Any], base_path: Path, overrides: Mapping[str, Any]) -> Scenario:
    """The scenario of the base document with ``overrides`` (named after the base file)."""
    doc = apply_overrides(base_doc, overrides)
    return parse_scenario(doc, name=base_path.stem, base_dir=base_path.parent, path=base_path)


# --- reading ----------------------------------------------------------------------------------------------------
def _key(where: str, key: object) -> str:
    if not isinstance(key, str) or not key or any(not p.strip() or p != p.strip() for p in key.split(".")):
        raise ConfigError(f"{where}: {key!r} is not a dotted scenario key (e.g. 'controller.gains.beta_per_s')")
    return key


def _table(doc: Mapping[str, Any], name: str, where: str) -> Mapping[str, Any]:
    value = doc.get(name, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: {name} must be a table [{name}]", key=name)
    return value


def _axis(where: str, name: str, values: object) -> Axis:
    keys = tuple(_key(where, k.strip()) for k in name.split("+"))
    label = f"{where}: axes.{name!r}"
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{label} must be a non-empty array of values", key=f"axes.{name}")
    if len(keys) == 1:
        rows = tuple((v,) for v in values)
    else:
        if not all(isinstance(v, list) and len(v) == len(keys) for v in values):
            raise ConfigError(
                f"{label} joins {len(keys)} keys: each value must be an array of {len(keys)} values", key=f"axes.{name}"
            )
        rows = tuple(tuple(v) for v in values)
    if len({json.dumps(r, sort_keys=True) for r in rows}) != len(rows):
        raise ConfigError(f"{label} has repeated values", key=f"axes.{name}")
    return Axis(keys, rows)


def _sampled(where: str, distribution: str, key: str, values: object) -> Sampled:
    label = f"{where}: sample.{distribution}.{key!r}"
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{label} must be a non-empty array", key=f"sample.{distribution}.{key}")
    if distribution == "choice":
        return Sampled(key, distribution, tuple(values))
    ok = len(values) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    if not ok or not (math.isfinite(values[0]) and math.isfinite(values[1]) and values[0] < values[1]):
        raise ConfigError(f"{label} must be [low, high] with low < high, got {values!r}", key=f"sample.{distribution}")
    if distribution == "log_uniform" and values[0] <= 0:
        raise ConfigError(f"{label}: log_uniform needs low > 0, got {values!r}", key=f"sample.{distribution}")
    return Sampled(key, distribution, (float(values[0]), float(values[1])))


def _base_path(base: str, sweep_path: Path) -> Path:
    """The base scenario: absolute, relative to the sweep file, else to the working directory, else shipped."""
    candidate = Path(base)
    for option in (candidate,) if candidate.is_absolute() else (sweep_path.parent / candidate, candidate):
        if option.is_file():
            return option
    if not candidate.suffix:
        return resolve_scenario_path(base)  # a shipped scenario by name (or its error)
    raise ConfigError(
        f"{sweep_path}: base = {base!r}: no such file (relative to the sweep file: {sweep_path.parent / candidate})",
        key="base",
    )


def parse_sweep(doc: Mapping[str, Any], *, path: Path, name: str | None = None) -> SweepSpec:
    """Validate a sweep document (the parsed TOML of the file at ``path``) into a :class:`SweepSpec`.

    The base scenario is read, and parsed with ``[set]`` applied: an error there would fail every
    point, so it is raised here (naming the key); the axes' and samples' values are checked per point
    at run time (a bad value fails that point only).

    Raises:
        ConfigError: an unknown key, a bad axis or sample, a key given twice, a missing or invalid base.
    """
    where = str(path)
    unknown = sorted(set(doc) - set(SWEEP_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; known: {list(SWEEP_KEYS)}", key=unknown[0])
    base = doc.get("base")
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{where}: base must name the base scenario file (relative to the sweep file)", key="base")
    base_path = _base_path(base, path)
    try:
        text = base_path.read_text()
        base_doc = tomllib.loads(text)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{where}: base {base_path}: cannot read: {exc}", key="base") from exc
    axes = tuple(_axis(where, str(k), v) for k, v in _table(doc, "axes", where).items())
    fixed = tuple((_key(where, k), v) for k, v in _table(doc, "set", where).items())
    sample = dict(_table(doc, "sample", where))
    n_samples: Any = 1
    seed: Any = 0
    sampled: list[Sampled] = []
    if sample:
        extra = sorted(set(sample) - {"n", "seed", *DISTRIBUTIONS})
        if extra:
            raise ConfigError(f"{where}: unknown key(s) sample.{extra}; known: n, seed, {DISTRIBUTIONS}", key="sample")
        n_samples, seed = sample.get("n"), sample.get("seed", 0)
        for label, value, low in (("n", n_samples, 1), ("seed", seed, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ConfigError(f"{where}: sample.{label} must be an integer >= {low}, got {value!r}", key="sample")
        for dist in DISTRIBUTIONS:
            for k, v in _table(sample, dist, where).items():
                sampled.append(_sampled(where, dist, _key(where, k), v))
        if not sampled:
            raise ConfigError(f"{where}: [sample] draws nothing: add [sample.uniform] (or log_uniform, choice)")
    keys = [k for a in axes for k in a.keys] + [k for k, _ in fixed] + [s.key for s in sampled]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise ConfigError(f"{where}: key(s) {twice} given more than once (axes, set, sample)", key=twice[0])
    sweep_name = doc.get("name", name if name is not None else path.stem)
    description = doc.get("description", "")
    if not isinstance(sweep_name, str) or not sweep_name or not isinstance(description, str):
        raise ConfigError(f"{where}: name and description must be strings", key="name")
    spec = SweepSpec(
        name=sweep_name,
        description=description,
        base_path=base_path,
        base_doc=base_doc,
        base_sha=hashlib.sha256(text.encode()).hexdigest(),
        axes=axes,
        fixed=fixed,
        sampled=tuple(sampled),
        n_samples=int(n_samples),
        seed=int(seed),
        path=path,
    )
    try:
        spec.scenario(dict(fixed))
    except ConfigError as exc:
        raise ConfigError(f"{where}: the base {base_path} with [set]: {exc}", key=exc.key) from exc
    return spec


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (:func:`parse_sweep`).

    Raises:
        ConfigError: missing file, invalid TOML, or an invalid sweep (the message names the key).
    """
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ConfigError(f"sweep file {str(path)!r}: cannot read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from exc
    return parse_sweep(doc, path=p)
