"""PNG figures: written, non-empty, real PNG files, from a synthetic log and from a saved log.npz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sea_hri.app.plots import plot_clearance, plot_joint_space, plot_run, plot_task_space, plot_torque
from sea_hri.core.errors import ConfigError

PNG = b"\x89PNG\r\n\x1a\n"


def synthetic_log(N: int = 500, n: int = 2, m: int = 2) -> dict[str, np.ndarray]:
    t = np.arange(N) * 1e-3
    s = np.sin(np.outer(t, np.arange(1, max(n, m) + 1)))
    return {
        "t": t,
        "q": s[:, :n],
        "dq": s[:, :n],
        "theta": 1.01 * s[:, :n],
        "dtheta": s[:, :n],
        "theta_d": s[:, :n],
        "tau": np.cumsum(s[:, :n], axis=0),
        "e_o": 0.01 * s[:, :n],
        "x": s[:, :m],
        "x_d": 0.9 * s[:, :m],
        "f_e": s[:, :m],
        "w": np.clip(1.5 - 2 * t, 0, 1),
    }


def is_png(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:8] == PNG


def test_each_figure(tmp_path: Path) -> None:
    log = synthetic_log()
    assert is_png(plot_task_space(log, tmp_path / "a.png", task_kind="xz", title="t"))
    assert is_png(plot_task_space(synthetic_log(m=3, n=7), tmp_path / "b.png", task_kind="position"))
    assert is_png(plot_joint_space(synthetic_log(n=1, m=1), tmp_path / "c.png", K=[50.0]))
    assert is_png(plot_torque(log, tmp_path / "d.png"))
    series = np.where(log["t"] > 0.1, 0.05 - log["t"] / 10, np.inf)
    assert is_png(plot_clearance(log["t"], series, tmp_path / "sub" / "e.png"))


def test_plot_run_from_a_saved_log(tmp_path: Path) -> None:
    log = synthetic_log(n=1, m=1)
    np.savez(tmp_path / "log.npz", **log)
    with np.load(tmp_path / "log.npz") as data:
        files = plot_run(data, tmp_path / "figs", task_kind="joint", K=[50.0], summary={"scenario": "s"})
    assert [f.name for f in files] == ["joint_space.png", "torque.png"]
    assert all(is_png(f) for f in files)
    files = plot_run(
        synthetic_log(), tmp_path / "figs2", task_kind="xz", clearance=np.full(500, 0.1), obstacles_present=True
    )
    assert [f.name for f in files] == ["task_space.png", "torque.png", "clearance.png"]
    assert all(is_png(f) for f in files)


def test_missing_key_is_named(tmp_path: Path) -> None:
    log = synthetic_log()
    del log["e_o"]
    with pytest.raises(ConfigError, match="e_o"):
        plot_task_space(log, tmp_path / "x.png")
    with pytest.raises(ConfigError, match="task kind"):
        plot_run(synthetic_log(), tmp_path)
