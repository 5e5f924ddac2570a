"""Figures of a run in the layout of the paper, as PNG files (matplotlib, Agg canvas, no pyplot).

* :func:`plot_task_space`: Fig. 6 (a)–(d) for a Cartesian task: (a) the path ``x`` and the
  desired path ``x_d`` (in the task plane, or in 3-D for a ``position`` task), (b) the tracking
  error ``x − x_d`` per coordinate and its norm [m], (c) the interaction force ``f_e`` [N] and the
  weight factor ``w``, (d) the observation error ``e_o = θ_d − θ^_d`` per joint [rad].
* :func:`plot_joint_space`: the panels of Figs. 11–14 for a joint task (one-joint arm):
  (a) ``q`` and ``q_d`` [rad], (b) ``Δq = q − q_d`` [rad], (c) the SEA output torque
  ``τ_o = K(θ − q)`` [N·m], (d) ``e_o`` [rad], (e) the control output ``τ`` [N·m], (f) ``w``.
* :func:`plot_torque`: ``τ`` per joint and the per-step change ``|τ_k − τ_{k−1}|`` (smoothness).
* :func:`plot_clearance`: the smallest arm–obstacle distance over time [m].

Every function takes a log as a mapping of arrays (``numpy.load`` of ``log.npz``) or an object with
those attributes (:class:`sea_hri.sim.simulation.SimulationLog`) and writes one PNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ConfigError

_DPI = 110


def _get(log: Any, key: str) -> np.ndarray:
    value = log.get(key) if isinstance(log, Mapping) else getattr(log, key, None)
    if value is None:
        try:
            value = log[key]
        except (KeyError, TypeError, IndexError):
            raise ConfigError(f"log: key {key!r} is missing") from None
    array = np.asarray(value, dtype=float)
    return array


def _figure(rows: int, cols: int = 1, size: tuple[float, float] = (8.0, 9.0)) -> tuple[Any, Any]:
    # here, not at the top: matplotlib takes ~1 s to import, and only --plot needs it
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path


def _columns(a: np.ndarray) -> np.ndarray:
    return a[:, None] if a.ndim == 1 else a


def _labels(kind: str, m: int) -> list[str]:
    names = {"xy": ["x", "y"], "xz": ["x", "z"], "yz": ["y", "z"], "position": ["x", "y", "z"]}
    return names.get(kind, [f"x{i + 1}" for i in range(m)])


def plot_task_space(log: Any, path: str | Path, *, task_kind: str = "position", title: str = "") -> Path:
    """Fig. 6 (a)–(d) of a Cartesian-task run into ``path`` (PNG)."""
    t = _get(log, "t")
    x, x_d = _columns(_get(log, "x")), _columns(_get(log, "x_d"))
    f_e, w, e_o = _columns(_get(log, "f_e")), _get(log, "w").reshape(-1), _columns(_get(log, "e_o"))
    m = x.shape[1]
    labels = _labels(task_kind, m)
    fig, ax = _figure(2, 2, (11.0, 8.0))
    a, b, c, d = ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]
    if m == 3:  # a 3-D path: a 3-D axes in place of the planar one
        a.remove()
        a = fig.add_subplot(2, 2, 1, projection="3d")
        a.plot(x_d[:, 0], x_d[:, 1], x_d[:, 2], "--", color="tab:green", label="desired $x_d$")
        a.plot(x[:, 0], x[:, 1], x[:, 2], color="tab:blue", lw=1.2, label="actual $x$")
        a.plot(x[:1, 0], x[:1, 1], x[:1, 2], "o", color="tab:blue", label="start")
        a.set_xlabel("x [m]")
        a.set_ylabel("y [m]")
        a.set_zlabel("z [m]")
        a.set_box_aspect(np.maximum(np.ptp(np.vstack([x, x_d]), axis=0), 1e-3))
    elif m == 2:
        i, j = 0, 1
        a.plot(x_d[:, i], x_d[:, j], "--", color="tab:green", label="desired $x_d$")
        a.plot(x[:, i], x[:, j], color="tab:blue", lw=1.2, label="actual $x$")
        a.plot(x[:1, i], x[:1, j], "o", color="tab:blue", label="start")
        a.set_xlabel(f"{labels[i]} [m]")
        a.set_ylabel(f"{labels[j]} [m]")
        a.set_aspect("equal", adjustable="datalim")
    else:
        a.plot(t, x[:, 0], label="x")
        a.plot(t, x_d[:, 0], "--", label="x_d")
        a.set_xlabel("t [s]")
    a.set_title("(a) path")
    a.legend(fontsize=8)
    err = x - x_d
    for k in range(m):
        b.plot(t, err[:, k], lw=1.0, label=f"$\\Delta {labels[k]}$")
    b.plot(t, np.linalg.norm(err, axis=1), color="k", lw=1.2, label="$\\|x - x_d\\|$")
    b.set_title("(b) tracking error [m]")
    b.set_xlabel("t [s]")
    b.legend(fontsize=8)
    for k in range(f_e.shape[1]):
        c.plot(t, f_e[:, k], lw=1.0, label=f"$f_{{e,{labels[k] if k < len(labels) else k}}}$")
    c.set_ylabel("force [N]")
    c.set_xlabel("t [s]")
    c.set_title("(c) interaction force and weight factor")
    cw = c.twinx()
    cw.plot(t, w, color="tab:red", lw=1.2, label="w")
    cw.set_ylim(-0.05, 1.05)
    cw.set_ylabel("weight factor w", color="tab:red")
    handles = c.get_legend_handles_labels()
    extra = cw.get_legend_handles_labels()
    cw.legend(handles[0] + extra[0], handles[1] + extra[1], fontsize=8, loc="lower left", framealpha=0.8)
    for k in range(e_o.shape[1]):
        d.plot(t, e_o[:, k], lw=1.0, label=f"$e_{{o,{k + 1}}}$")
    d.set_title("(d) observation error $e_o = \\theta_d - \\hat\\theta_d$ [rad]")
    d.set_xlabel("t [s]")
    d.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return _save(fig, Path(path))


def plot_joint_space(log: Any, path: str | Path, *, K: Sequence[float] | np.ndarray, title: str = "") -> Path:
    """The panels (a)–(e) of Figs. 11–14 and the weight factor, for a joint-task run, into ``path``."""
    t = _get(log, "t")
    q, q_d = _columns(_get(log, "q")), _columns(_get(log, "x_d"))
    theta, tau = _columns(_get(log, "theta")), _columns(_get(log, "tau"))
    e_o, w = _columns(_get(log, "e_o")), _get(log, "w").reshape(-1)
    tau_o = np.asarray(K, dtype=float) * (theta - q)
    fig, ax = _figure(6, 1, (8.0, 12.0))
    panels = [
        ("(a) angle [rad]", [(q, "q"), (q_d, "$q_d$")]),
        ("(b) tracking error $\\Delta q = q - q_d$ [rad]", [(q - q_d, "$\\Delta q$")]),
        ("(c) SEA output torque $\\tau_o = K(\\theta - q)$ [N·m]", [(tau_o, "$\\tau_o$")]),
        ("(d) observation error $e_o$ [rad]", [(e_o, "$e_o$")]),
        ("(e) control output $\\tau$ [N·m]", [(tau, "$\\tau$")]),
        ("(f) weight factor w", [(w[:, None], "w")]),
    ]
    for axis, (name, series) in zip(ax[:, 0], panels):
        for values, label in series:
            for k in range(values.shape[1]):
                style = "--" if label == "$q_d$" else "-"
                axis.plot(t, values[:, k], style, lw=1.0, label=label if values.shape[1] == 1 else f"{label} {k + 1}")
        axis.set_title(name, fontsize=9)
        axis.legend(fontsize=7, loc="upper right")
    ax[-1, 0].set_xlabel("t [s]")
    ax[-1, 0].set_ylim(-0.05, 1.05)
    if title:
        fig.suptitle(title)
    return _save(fig, Path(path))


def plot_torque(log: Any, path: str | Path, *, title: str = "") -> Path:
    """Motor torque per joint and its per-step change into ``path``."""
    t = _get(log, "t")
    tau = _columns(_get(log, "tau"))
    fig, ax = _figure(2, 1, (8.0, 6.0))
    for k in range(tau.shape[1]):
        ax[0, 0].plot(t, tau[:, k], lw=1.0, label=f"$\\tau_{k + 1}$")
    ax[0, 0].set_title("motor torque $\\tau$ [N·m]")
    ax[0, 0].legend(fontsize=7, ncol=min(7, tau.shape[1]))
    if len(t) > 1:
        ax[1, 0].semilogy(t[1:], np.maximum(np.abs(np.diff(tau, axis=0)).max(axis=1), 1e-12), lw=1.0, color="k")
    ax[1, 0].set_title("per-step change $\\max_i |\\tau_{i,k} - \\tau_{i,k-1}|$ [N·m]")
    ax[1, 0].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return _save(fig, Path(path))


def plot_clearance(t: np.ndarray, clearance_m: np.ndarray, path: str | Path, *, title: str = "") -> Path:
    """Smallest arm–obstacle distance over time (``inf``: no obstacle present) into ``path``."""
    t = np.asarray(t, dtype=float)
    c = np.asarray(clearance_m, dtype=float)
    fig, ax = _figure(1, 1, (8.0, 3.5))
    keep = np.isfinite(c)  # evaluated samples (every k-th step) while an obstacle is present
    ts, cs = t[keep], c[keep]
    if len(ts) > 2:  # break the line where obstacles are absent (gaps longer than the sampling)
        gaps = np.flatnonzero(np.diff(ts) > 1.5 * np.median(np.diff(ts))) + 1
        ts, cs = np.insert(ts, gaps, np.nan), np.insert(cs, gaps, np.nan)
    ax[0, 0].plot(ts, cs, color="tab:purple", lw=1.2)
    ax[0, 0].axhline(0.0, color="tab:red", lw=0.8, ls="--")
    ax[0, 0].set_title("smallest clearance arm–obstacle [m]")
    ax[0, 0].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return _save(fig, Path(path))


def plot_run(
    log: Any,
    out_dir: str | Path,
    *,
    robot: Any = None,
    task_kind: str | None = None,
    K: Sequence[float] | np.ndarray | None = None,
    summary: Mapping[str, Any] | None = None,
    clearance: np.ndarray | None = None,
    obstacles_present: bool = False,
) -> list[Path]:
    """Every figure that applies to a run, into ``out_dir``.

    Args:
        log: The run's log.
        out_dir: Directory of the PNG files.
        robot: The robot (gives the task kind and ``K``), or pass ``task_kind`` and ``K``.
        summary: The run's summary (titles).
        clearance: Clearance series [m] (N,), if obstacles.
        obstacles_present: Whether to draw the clearance figure.

    Returns:
        The files written: ``task_space.png`` (Cartesian task) or ``joint_space.png`` (joint
        task), ``torque.png``, and ``clearance.png`` with obstacles.
    """
    out = Path(out_dir)
    kind = task_kind or (robot.task.kind if robot is not None else None)
    if kind is None:
        raise ConfigError("plot_run needs the robot or its task kind")
    title = ""
    if summary is not None:
        title = f"{summary.get('scenario', '')} ({summary.get('controller', '')})"
    files = []
    if kind == "joint":
        stiffness = K if K is not None else (robot.sea.K if robot is not None else None)
        if stiffness is None:
            raise ConfigError("plot_run needs the SEA stiffness K for a joint task")
        files.append(plot_joint_space(log, out / "joint_space.png", K=stiffness, title=title))
    else:
        files.append(plot_task_space(log, out / "task_space.png", task_kind=kind, title=title))
    files.append(plot_torque(log, out / "torque.png", title=title))
    if obstacles_present and clearance is not None:
        files.append(plot_clearance(_get(log, "t"), clearance, out / "clearance.png", title=title))
    return files
