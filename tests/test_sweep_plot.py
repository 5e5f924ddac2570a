"""Figures of a sweep: heatmap cells (means, gaps, failed points), lines and heatmaps written as PNG, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sea_hri.core.errors import ConfigError
from sea_hri.sweep.dask import RESULTS_FILE, row_of, schema, write_results
from sea_hri.sweep.plot import cell_grid, input_columns, plot_sweep
from sea_hri.sweep.run import STATUS_FAILED, STATUS_OK, empty_figures
from sea_hri.sweep.spec import parse_sweep

BASE = str(Path(__file__).resolve().parent.parent / "scenarios" / "paper_fig6.toml")
KQ, BETA, DQ = (
    "controller.gains.K_q_Nms_per_rad",
    "controller.gains.beta_per_s",
    "robot.sea.defaults.link_damping_Nms_per_rad",
)


def fake_results(tmp_path: Path) -> Path:
    """A results file of a 3 x 2 x 2 grid with made-up figures (no runs): peak = K_q + beta / 100 + D_q, the
    point K_q = 30, beta = 150, D_q = 10 failed, diverged_at_s only where K_q = 10."""
    spec = parse_sweep(
        {"base": BASE, "axes": {KQ: [10.0, 20.0, 30.0], BETA: [100.0, 150.0], DQ: [0.5, 10.0]}},
        path=tmp_path / "s.toml",
    )
    points = spec.points()
    table_schema = schema(spec, points)
    rows = []
    for p in points:
        kq, beta, dq = p.inputs[KQ], p.inputs[BETA], p.inputs[DQ]
        result = {
            "status": STATUS_OK,
            "error": None,
            "traceback": None,
            "task_wall_s": 1.0,
            "worker": "w",
            **empty_figures(),
        }
        if (kq, beta, dq) == (30.0, 150.0, 10.0):
            result.update(status=STATUS_FAILED, error="RuntimeError: boom")
        else:
            result["release.peak_Nm"] = kq + beta / 100.0 + dq
            result["diverged_at_s"] = 5.0 if kq == 10.0 else None
            result["diverged"] = kq == 10.0
        rows.append(row_of(p, result, table_schema))
    write_results(tmp_path / RESULTS_FILE, rows, table_schema)
    return tmp_path / RESULTS_FILE


def test_cells_are_the_figures_with_gaps_and_failures(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    path = fake_results(tmp_path)
    rows = pq.read_table(path).to_pylist()
    assert input_columns(path) == [KQ, BETA, DQ]
    grid, failed = cell_grid(rows, "release.peak_Nm", KQ, BETA, {DQ: 10.0})
    expected = np.array([[kq + b / 100 + 10.0 for kq in (10.0, 20.0, 30.0)] for b in (100.0, 150.0)])
    expected[1, 2] = np.nan
    np.testing.assert_array_equal(grid, expected)
    assert failed.tolist() == [[False, False, False], [False, False, True]]
    # over both D_q values: the mean of the two (the failed cell keeps the one finite value)
    mean, _ = cell_grid(rows, "release.peak_Nm", KQ, BETA)
    assert mean[0, 0] == pytest.approx(((10.0 + 1.0 + 0.5) + (10.0 + 1.0 + 10.0)) / 2)
    assert mean[1, 2] == pytest.approx(30.0 + 1.5 + 0.5)
    div, _ = cell_grid(rows, "diverged_at_s", KQ, BETA, {DQ: 0.5})
    assert div[:, 0].tolist() == [5.0, 5.0] and np.isnan(div[:, 1:]).all()  # None: did not diverge
    flag, _ = cell_grid(rows, "diverged", KQ, BETA, {DQ: 0.5})
    assert flag[:, 0].tolist() == [1.0, 1.0] and flag[:, 1:].tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_heatmaps_and_lines_are_written(tmp_path: Path) -> None:
    path = fake_results(tmp_path)
    heat = plot_sweep(path, ["diverged_at_s", "release.peak_Nm"], KQ, BETA)
    assert heat.name == "diverged_at_s+release_peak_Nm_over_K_q_Nms_per_rad_beta_per_s.png"
    with Image.open(heat) as image:
        width, height = image.size
        # two rows of panels (figures), two columns (the D_q values)
        assert width > 700 and height > 600 and len(set(np.asarray(image.convert("L")).ravel())) > 20
    lines = plot_sweep(path, ["release.peak_Nm"], BETA, out=tmp_path / "l.png")
    assert lines == tmp_path / "l.png" and lines.stat().st_size > 10_000


@pytest.mark.parametrize(
    ("figures", "x", "y", "match"),
    [
        (["release.peak_Nm"], "simulation.duration_s", None, "not an input"),
        (["nope"], KQ, None, "not a figure"),
        (["error"], KQ, None, "not a number"),
        ([KQ], BETA, None, "not a figure"),
        (["release.peak_Nm"], KQ, KQ, "must differ"),
        ([], KQ, None, "at least one figure"),
    ],
)
def test_bad_requests_name_the_column(tmp_path: Path, figures: list[str], x: str, y: str | None, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        plot_sweep(fake_results(tmp_path), figures, x, y)


def test_too_many_panels_are_refused(tmp_path: Path) -> None:
    spec = parse_sweep(
        {"base": BASE, "axes": {KQ: [1.0, 2.0], BETA: [1.0, 2.0], DQ: [float(i) for i in range(9)]}},
        path=tmp_path / "s.toml",
    )
    points = spec.points()
    table_schema = schema(spec, points)
    ok = {"status": STATUS_OK, "error": None, "traceback": None, "task_wall_s": 1.0, "worker": "w", **empty_figures()}
    write_results(tmp_path / RESULTS_FILE, [row_of(p, ok, table_schema) for p in points], table_schema)
    with pytest.raises(ConfigError, match="9 combinations"):
        plot_sweep(tmp_path / RESULTS_FILE, ["release.peak_Nm"], KQ, BETA)
    assert math.isfinite(plot_sweep(tmp_path / RESULTS_FILE, ["release.peak_Nm"], KQ).stat().st_size)
