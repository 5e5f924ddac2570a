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


def sweep_log(N: int = 4000) -> dict[str, np.ndarray]:
    """A 3-D (position task) run like ur5_obstacle: a line sweep along y at x = 0.44 m, z = 0.4 m,
    pushed up over an obstacle by a human (w = 0) from 2 to 6 s."""
    t = np.arange(N) * 4e-3
    x_d = np.c_[0.44 + 1e-4 * np.sin(t), 0.11 + 0.3 * np.sin(0.4 * t - np.pi / 2), np.full(N, 0.4)]
    bump = np.clip(np.sin(np.pi * (t - 2.0) / 4.0), 0, None) * ((t > 2) & (t < 6))
    x = x_d + np.c_[np.zeros(N), np.zeros(N), 0.15 * bump]
    w = np.where((t > 2) & (t < 6), 0.0, 1.0)
    f = np.c_[3 * bump, -2 * bump, 6 * bump]
    log = synthetic_log(N, n=6, m=3)
    log.update(t=t, x=x, x_d=x_d, w=w, f_e=f)
    return log


BOX = {
    "name": "box",
    "shape": "box",
    "size_m": [0.08, 0.08, 0.08],
    "position_m": [0.44, 0.11, 0.37],
    "appears_at_s": 1.0,
}


def _tick_labels_overlap(axis, renderer) -> list[tuple[str, str]]:
    bad = []
    for ticks in (axis.get_xticklabels(), axis.get_yticklabels()):
        boxes = [
            (lab.get_text(), lab.get_window_extent(renderer)) for lab in ticks if lab.get_text() and lab.get_visible()
        ]
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                if boxes[i][1].overlaps(boxes[j][1]):
                    bad.append((boxes[i][0], boxes[j][0]))
    return bad


def _legend_covers(axis, renderer) -> float:
    """Fraction of the plotted points of an axis that its legend box covers."""
    legend = axis.get_legend()
    if legend is None:
        return 0.0
    box = legend.get_window_extent(renderer)
    points = np.vstack(
        [axis.transData.transform(line.get_xydata()) for line in axis.get_lines() if len(line.get_xydata())]
    )
    inside = (points[:, 0] > box.x0) & (points[:, 0] < box.x1) & (points[:, 1] > box.y0) & (points[:, 1] < box.y1)
    return float(inside.mean())


@pytest.mark.parametrize("case", ["sweep", "fig6"])
def test_task_space_figure_is_readable(case: str) -> None:
    from sea_hri.app.plots import task_space_figure

    if case == "sweep":
        fig = task_space_figure(sweep_log(), task_kind="position", obstacles=[BOX])
    else:  # Fig. 6 (c): a 5 N push on both axes while w = 0
        log = synthetic_log(2000)
        push = (log["t"] > 0.8) & (log["t"] < 1.2)
        log["f_e"] = np.where(push[:, None], 5.0, 0.0) * np.ones((1, 2))
        log["w"] = np.where(push, 0.0, 1.0)
        fig = task_space_figure(log, task_kind="xz")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = {ax.get_title(): ax for ax in fig.axes if ax.get_title()}
    path = next(ax for title, ax in axes.items() if title.startswith("(a)"))
    force = axes["(c) interaction force and weight factor"]
    w_axis = next(ax for ax in fig.axes if ax.get_ylabel() == "w")
    assert path.name == "rectilinear"  # a 2-D view, never the 3-D axes whose ticks collided
    for ax in fig.axes:
        assert _tick_labels_overlap(ax, renderer) == [], ax.get_title()
        assert _legend_covers(ax, renderer) < 0.02, ax.get_title()
    # force and w on their own axes, one above the other
    assert w_axis is not force and not w_axis.get_window_extent(renderer).overlaps(force.get_window_extent(renderer))
    assert [line.get_label() for line in w_axis.get_lines() if not line.get_label().startswith("_")] == ["w"]
    assert all(line.get_label() != "w" for line in force.get_lines())
    styles = {line.get_linestyle() for line in force.get_lines() if line.get_label().startswith("$f")}
    assert len(styles) == (3 if case == "sweep" else 2)  # coinciding components stay visible
    if case == "sweep":
        assert path.get_title() == "(a) path (y–z view)" and path.get_xlabel() == "y [m]"
        assert len(path.patches) == 1  # the box, drawn
        # its appearance is marked on the time panels
        marks = [line for line in force.get_lines() if np.allclose(line.get_xdata(), 1.0)]
        assert marks and any("box appears" in text.get_text() for text in force.texts)


def test_joint_experiments_side_by_side(tmp_path: Path) -> None:
    from sea_hri.app.plots import plot_joint_experiments

    robot_in_charge = synthetic_log(n=1, m=1)
    human = synthetic_log(n=1, m=1)
    human["w"] = np.zeros_like(human["w"])
    human["q"] = 3.0 * human["q"]  # pushed far (rows share their y range across columns)
    out = plot_joint_experiments({"Fig. 11": robot_in_charge, "Fig. 12": human}, tmp_path / "vb.png", K=[50.0])
    assert is_png(out)
    with pytest.raises(ConfigError, match="at least one"):
        plot_joint_experiments({}, tmp_path / "none.png", K=[50.0])
