"""``sea-hri replay BLACKBOX [--out LOG.npz] [--html FILE] [--plot DIR] [--config CONFIG]``: a drive run's log.

Converts the black box of ``sea-hri drive`` (:mod:`sea_hri.drivers.rt.blackbox`) into the log format of
``sea-hri run`` (the keys of :data:`sea_hri.sim.simulation.NPZ_KEYS`), which the viewer
(:func:`sea_hri.viz.log.load_log`, ``--html``) and the plots take:

* rows: the cycles with a fresh measurement (a cycle whose TPDOs were missing has no ``q``);
* ``t, q, dq, theta, dtheta``: as measured; ``tau``: the torque sent (after the supervisor);
* ``x``: the task coordinates of ``q`` (the robot's task kinematics); ``x_d``: the run's trajectory at
  ``t`` (the drive configuration named in the black box, or ``--config``; a joint-space trajectory of
  the PD stand-in through the task kinematics);
* ``w``: the controller's weight factor, forward-filled over cycles without one (1 before the first: a
  controller without a weight factor is always in charge);
* ``f_e``: the force sensor's task force when the run had one (``[force_sensor]``), else **zeros** (the
  emulated human pushes the plant, no sensor measured it); ``theta_d``, ``e_o``: NaN (controller
  internals are not in the black box).

The raw per-drive objects of the black box (``raw_statusword``, ``raw_position``, ``raw_velocity``,
``raw_spring``, ``raw_joint``, ``raw_emcy``) are copied into the ``.npz`` as they are.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError
from ..drivers.config import assemble, load_drive_config
from ..drivers.rt.blackbox import read_blackbox
from ..model.kinematics import TaskKinematics
from ..sim.simulation import NPZ_KEYS


def blackbox_to_log(path: str | Path, config: str | Path | None = None) -> dict[str, np.ndarray]:
    """The log arrays of a drive run's black box (see the module docstring).

    Raises:
        ConfigError: not a black box, no record with a measurement, or the drive configuration
            (``config``, default the one named in the black box) cannot be loaded.
    """
    bb = read_blackbox(path)
    source = config if config is not None else bb.meta.get("config")
    if not source:
        raise ConfigError(f"{path}: the black box names no drive configuration; pass --config")
    cfg = load_drive_config(source)
    asm = assemble(cfg)
    robot = asm.robot
    fresh = bb["fresh"][:, 0] > 0.5
    if not fresh.any():
        raise ConfigError(f"{path}: no cycle with a measurement ({bb.records} records)")
    if bb["q"].shape[1] != robot.n:
        raise ConfigError(f"{path}: 'q' has {bb['q'].shape[1]} columns, robot {robot.name!r} has {robot.n} joints")
    t = bb["t"][fresh, 0]
    q, dq = bb["q"][fresh], bb["dq"][fresh]
    kin = TaskKinematics(robot)
    x = np.empty((len(t), robot.m))
    for i in range(len(t)):
        kin.update(q[i], dq[i])
        x[i] = kin.x
    joint_space = cfg.controller is not None and cfg.controller.kind == "pd"  # the stand-in tracks q_d
    x_d = np.empty((len(t), robot.m))
    for i, tt in enumerate(t):
        target = np.asarray(asm.trajectory.evaluate(float(tt))[0], dtype=float)
        if joint_space and robot.task.kind != "joint":
            kin.update(target, np.zeros(robot.n))  # x_d = the task coordinates of q_d
            target = kin.x
        x_d[i] = target
    w = bb["w"][:, 0].copy()
    last = 1.0
    for i in range(len(w)):  # forward-fill over the cycles without a weight factor
        if np.isfinite(w[i]):
            last = w[i]
        else:
            w[i] = last
    tau = bb["tau_out"][fresh]
    tau = np.where(np.isfinite(tau), tau, 0.0)  # stopped cycles: no controller torque (the drives hold)
    nan = np.full((len(t), robot.n), np.nan)
    log = {
        "t": t,
        "q": q,
        "dq": dq,
        "theta": bb["theta"][fresh],
        "dtheta": bb["dtheta"][fresh],
        "theta_d": nan,
        "tau": tau,
        "e_o": nan.copy(),
        "x": x,
        "x_d": x_d,
        "f_e": bb["f_e"][fresh] if "f_e" in bb.data else np.zeros((len(t), robot.m)),
        "w": w[fresh],
    }
    assert set(log) == set(NPZ_KEYS)
    log["f_e_measured"] = np.array("f_e" in bb.data)
    for name in bb.data:
        if name.startswith("raw_"):
            log[name] = bb[name][fresh]
    return log


def _handler(args: argparse.Namespace) -> int:
    try:
        log = blackbox_to_log(args.blackbox, args.config)
    except (ConfigError, OSError) as exc:
        print(f"sea-hri replay: {exc}", file=sys.stderr)
        return 2
    bb_path = Path(args.blackbox)
    out = Path(args.out) if args.out else bb_path.with_name("log.npz")
    np.savez_compressed(out, **log)  # type: ignore[arg-type]  # numpy's stub wants **kwds: ArrayLike
    measured = bool(log["f_e_measured"])
    print(
        f"log: {out} ({len(log['t'])} rows; "
        + ("f_e from the force sensor)" if measured else "f_e not measured: zeros)")
    )
    if args.html or args.plot:
        cfg = load_drive_config(args.config or read_blackbox(bb_path).meta["config"])
        robot = assemble(cfg).robot
        if args.html:
            from ..viz.replay import export_html

            print(f"html: {export_html(robot, log, args.html)}")
        if args.plot:
            from .plots import plot_run

            for p in plot_run(log, args.plot, robot=robot):
                print(f"plot: {p}")
    return 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Add the ``replay`` subcommand to an argparse ``subparsers`` object; returns its parser."""
    p = subparsers.add_parser(
        "replay",
        help="turn a drive run's black box into a log the viewer and the plots take",
        description="Convert the black box of a `sea-hri drive` run (blackbox.bin: every cycle's measurements, "
        "commands, raw counts, statuswords and EMCY codes) into a log.npz that `--html`, the plots and "
        "sea_hri.viz.load_log take, as for a simulated run.",
    )
    p.add_argument("blackbox", help="blackbox.bin of a sea-hri drive run")
    p.add_argument("--out", default=None, metavar="LOG", help="output .npz (default: log.npz next to the black box)")
    p.add_argument("--config", default=None, metavar="CONFIG", help="drive configuration (default: the one logged)")
    p.add_argument("--html", default=None, metavar="FILE", help="also write a self-contained HTML replay")
    p.add_argument("--plot", default=None, metavar="DIR", help="also write the PNG figures into DIR")
    p.set_defaults(func=_handler, handler=_handler)
    return p
