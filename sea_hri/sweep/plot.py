"""Figures of a sweep over its inputs: lines over one axis, or heatmaps over two (PNG, matplotlib Agg).

:func:`plot_sweep` reads ``results.parquet`` and draws one row of panels per figure column (e.g.
``diverged_at_s``, ``release.peak_Nm``):

* one input ``x``: the figure against ``x``, one line per combination of the other inputs (a scatter
  of every point when there are more than :data:`MAX_LINES` combinations, as for random samples);
* two inputs ``x``, ``y``: a heatmap over ``x`` × ``y`` (cells annotated), one panel per combination of
  the other inputs (Fig. 7 of the paper generalised: e.g. divergence and release peak over
  ``(K_q, β)``, a panel per ``D_q``); cells holding several points show their mean.

A ``None`` figure (e.g. ``diverged_at_s`` of a run that did not diverge) is a gap, drawn ``-``; a failed
point is drawn ``failed``. Booleans count as 0 / 1.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from ..core.errors import ConfigError
from .run import STATUS_FAILED

#: Above this many combinations of the other inputs, the lines become one scatter.
MAX_LINES = 10
#: Most panels per figure of a heatmap (combinations of the other inputs).
MAX_PANELS = 8
_DPI = 110


def input_columns(path: str | Path) -> list[str]:
    """The input columns of a results file (the sweep's varying dotted keys), in order."""
    try:
        schema = pq.read_schema(path)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the results: {exc}") from exc
    return [f.name for f in schema if f.metadata and b"kind" in f.metadata]


def _value(row: Mapping[str, Any], figure: str) -> float:
    value = row.get(figure)
    if value is None:
        return math.nan
    return float(value)


def _label(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _sorted_unique(values: Sequence[Any]) -> list[Any]:
    unique = list(dict.fromkeys(values))
    try:
        return sorted(unique)
    except TypeError:
        return unique


def _title(keys: Sequence[str], combo: Sequence[Any]) -> str:
    return ", ".join(f"{k.rsplit('.', 1)[-1]} = {_label(v)}" for k, v in zip(keys, combo))


def plot_sweep(
    results: str | Path,
    figures: Sequence[str],
    x: str,
    y: str | None = None,
    out: str | Path | None = None,
) -> Path:
    """Draw ``figures`` of a sweep's results over input ``x`` (lines) or ``x`` × ``y`` (heatmaps) into a PNG.

    Args:
        results: The ``results.parquet`` of a sweep.
        figures: Figure columns (e.g. ``"diverged_at_s"``, ``"release.peak_Nm"``), one row of panels each.
        x: Input column (a dotted key of the sweep's axes or samples).
        y: Second input column: heatmaps.
        out: The PNG (default: next to the results, ``<figures>_over_<x>[_<y>].png``).

    Returns:
        The PNG written.

    Raises:
        ConfigError: an unknown column, a non-numeric figure, or too many panels (names them).
    """
    path = Path(results)
    inputs = input_columns(path)
    rows: list[dict[str, Any]] = pq.read_table(path).to_pylist()
    if not rows:
        raise ConfigError(f"{path}: no results to plot")
    columns = set(rows[0])
    for key in (x, *(() if y is None else (y,))):
        if key not in inputs:
            raise ConfigError(f"{key!r} is not an input of the sweep; inputs: {inputs}", key=key)
    if y == x:
        raise ConfigError("--x and --y must differ", key="--y")
    if not figures:
        raise ConfigError("name at least one figure to plot", key="--figure")
    for figure in figures:
        if figure not in columns or figure in inputs:
            known = sorted(c for c in columns if c not in inputs)
            raise ConfigError(f"{figure!r} is not a figure of the results; figures: {known}", key=figure)
        if any(isinstance(r[figure], str) for r in rows):
            raise ConfigError(f"{figure!r} is not a number", key=figure)
    others = [k for k in inputs if k not in (x, y)]
    combos = _sorted_unique([tuple(r[k] for k in others) for r in rows]) if others else [()]
    if out is None:
        name = "+".join(f.replace(".", "_") for f in figures)
        stem = f"{name}_over_{x.rsplit('.', 1)[-1]}" + ("" if y is None else f"_{y.rsplit('.', 1)[-1]}")
        out = path.parent / f"{stem}.png"
    if y is None:
        fig = _lines(rows, figures, x, others, combos)
    else:
        if len(combos) > MAX_PANELS:
            raise ConfigError(
                f"{len(combos)} combinations of the other inputs {others} (at most {MAX_PANELS} panels); "
                "sweep fewer of them, or plot lines",
                key="--y",
            )
        fig = _heatmaps(rows, figures, x, y, others, combos)
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(target, dpi=_DPI)
    return target


def _new_figure(n_rows: int, n_cols: int, size: tuple[float, float]) -> tuple[Any, Any]:
    # here, not at the top: matplotlib takes ~1 s to import, and only plotting needs it
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=_DPI)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(n_rows, n_cols, squeeze=False)


def _positions(values: Sequence[Any]) -> tuple[list[Any], dict[str, float], bool]:
    """Distinct values, their plot positions (by JSON text), and whether they are numbers."""
    unique = _sorted_unique(values)
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in unique)
    pos = {json.dumps(v): (float(v) if numeric else float(i)) for i, v in enumerate(unique)}
    return unique, pos, numeric


def _lines(
    rows: Sequence[Mapping[str, Any]], figures: Sequence[str], x: str, others: Sequence[str], combos: list[Any]
) -> Any:
    fig, axes = _new_figure(len(figures), 1, (8.0, 3.2 * len(figures) + 0.6))
    unique, pos, numeric = _positions([r[x] for r in rows])
    scatter = len(combos) > MAX_LINES
    for ax, figure in zip(axes[:, 0], figures):
        groups = [()] if scatter else combos
        for combo in groups:
            sel = [r for r in rows if scatter or tuple(r[k] for k in others) == combo]
            sel.sort(key=lambda r: pos[json.dumps(r[x])])
            xs = [pos[json.dumps(r[x])] for r in sel]
            ys = [_value(r, figure) for r in sel]
            label = "every point" if scatter else (_title(others, combo) or None)
            ax.plot(xs, ys, "o" if scatter else "o-", ms=4, label=label)
            for xv, r in zip(xs, sel):
                if r["status"] == STATUS_FAILED:
                    ax.axvline(xv, color="tab:red", lw=0.8, ls=":")
        ax.set_ylabel(figure)
        if not numeric:
            ax.set_xticks(list(pos.values()), [_label(v) for v in unique])
        ax.grid(True, alpha=0.3)
        if others or scatter:
            ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel(x)
    axes[0, 0].set_title("red dotted: failed points", fontsize=8, loc="right")
    return fig


def cell_grid(
    rows: Sequence[Mapping[str, Any]], figure: str, x: str, y: str, fixed: Mapping[str, Any] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The heatmap of ``figure`` over the distinct values of ``x`` (columns) and ``y`` (rows), both sorted.

    Args:
        rows: The results' rows.
        figure: The figure column (booleans count 0 / 1).
        x, y: The input columns.
        fixed: Only the rows with these values of the other inputs.

    Returns:
        ``(grid, failed)``: the mean of the finite values of each cell (``nan``: none), and whether a failed
        point sits in the cell; shape ``(len(y values), len(x values))``.
    """
    xs = _sorted_unique([r[x] for r in rows])
    ys = _sorted_unique([r[y] for r in rows])
    ix = {json.dumps(v): i for i, v in enumerate(xs)}
    iy = {json.dumps(v): i for i, v in enumerate(ys)}
    total = np.zeros((len(ys), len(xs)))
    count = np.zeros((len(ys), len(xs)))
    failed = np.zeros((len(ys), len(xs)), dtype=bool)
    for r in rows:
        if fixed and any(r[k] != v for k, v in fixed.items()):
            continue
        cy, cx = iy[json.dumps(r[y])], ix[json.dumps(r[x])]
        failed[cy, cx] |= r["status"] == STATUS_FAILED
        v = _value(r, figure)
        if math.isfinite(v):
            total[cy, cx] += v
            count[cy, cx] += 1
    grid = np.full(total.shape, np.nan)
    np.divide(total, count, out=grid, where=count > 0)
    return grid, failed


def _heatmaps(
    rows: Sequence[Mapping[str, Any]],
    figures: Sequence[str],
    x: str,
    y: str,
    others: Sequence[str],
    combos: list[Any],
) -> Any:
    xs = _sorted_unique([r[x] for r in rows])
    ys = _sorted_unique([r[y] for r in rows])
    n_cols = len(combos)
    fig, axes = _new_figure(len(figures), n_cols, (max(4.0, 0.55 * len(xs) + 2.2) * n_cols, 3.6 * len(figures)))
    for (i, figure), (j, combo) in itertools.product(enumerate(figures), enumerate(combos)):
        ax = axes[i, j]
        grid, failed = cell_grid(rows, figure, x, y, dict(zip(others, combo)))
        masked = np.ma.masked_invalid(grid)
        from matplotlib import colormaps

        cmap = colormaps["viridis"].with_extremes(bad="0.85")
        image = ax.imshow(masked, origin="lower", aspect="auto", cmap=cmap)
        finite = grid[np.isfinite(grid)]
        if finite.size:  # a colour bar of nothing would show a made-up range
            fig.colorbar(image, ax=ax, shrink=0.85).set_label(figure, fontsize=8)
        mid = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
        for cy, cx in itertools.product(range(len(ys)), range(len(xs))):
            v = grid[cy, cx]
            text = (
                "failed" if failed[cy, cx] and not math.isfinite(v) else ("-" if not math.isfinite(v) else f"{v:.3g}")
            )
            color = "black" if not math.isfinite(v) or v > mid else "white"
            ax.text(cx, cy, text, ha="center", va="center", fontsize=7, color=color)
        ax.set_xticks(range(len(xs)), [_label(v) for v in xs], fontsize=7)
        ax.set_yticks(range(len(ys)), [_label(v) for v in ys], fontsize=7)
        ax.set_xlabel(x, fontsize=8)
        ax.set_ylabel(y, fontsize=8)
        ax.set_title(f"{figure}" + (f"\n{_title(others, combo)}" if others else ""), fontsize=9)
    fig.text(0.005, 0.005, "-: no value (e.g. did not diverge); failed: the point failed", fontsize=7, color="0.3")
    return fig
