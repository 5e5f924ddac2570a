"""Sweeps: families of runs of one scenario, on Dask distributed, with their results in one Parquet table.

* :mod:`.spec`: the sweep file (a base scenario, a grid of axes, seeded random samples, fixed overrides by
  dotted scenario key), validated into a :class:`~.spec.SweepSpec` and its :class:`~.spec.Point` s;
* :mod:`.run`: one point run headless into one row of figures (never raises);
* :mod:`.dask`: one Dask task per point on a ``LocalCluster`` or an existing scheduler, ``results.parquet``
  written as rows come, resumed on a rerun;
* :mod:`.plot`: figures over one input (lines) or two (heatmaps).

The command line is ``sea-hri sweep`` and ``sea-hri plot-sweep`` (:mod:`sea_hri.app.sweep`); see ``docs/sweeps.md``.
The package sits above :mod:`sea_hri.app` (it runs :func:`sea_hri.app.run.run_scenario` and uses the figures of
:mod:`sea_hri.app.summary` and :mod:`sea_hri.app.robustness`); only the command module of ``app`` imports it.
"""

from .spec import Axis, Point, SweepSpec, apply_overrides, load_sweep, parse_sweep

__all__ = ["Axis", "Point", "SweepSpec", "apply_overrides", "load_sweep", "parse_sweep"]
