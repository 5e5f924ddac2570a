"""Running a sweep on Dask distributed: one task per point, results in ``DIR/results.parquet``, resumable.

:func:`run_sweep` submits :func:`sea_hri.sweep.run.run_point` once per point to a Dask ``distributed``
client: a ``LocalCluster`` on this machine by default (``workers`` processes, one thread each, on 127.0.0.1,
its HTTP server on a free loopback port), or an existing scheduler at ``scheduler`` (``tcp://HOST:PORT``:
e.g. a Slurm cluster made by ``dask-jobqueue``, see ``docs/sweeps.md``). Rows are written to
``DIR/results.parquet`` as they come (at most every :data:`WRITE_EVERY_S`, and at the end, also on Ctrl-C),
one per point: ``point_id``, ``index``, ``status``, ``error``, ``traceback``, ``task_wall_s``, ``task_cpu_s``,
``worker``, the inputs (a column per varying dotted key), ``overrides`` (every override of the point as JSON)
and the figures of :data:`sea_hri.sweep.run.FIGURES`.

A rerun into the same directory resumes: the points already in the file (by ``point_id``) are not run again
(failed ones neither, unless ``retry_failed``). A point whose task fails, even by a lost worker, is a row with
``status = "failed"`` and the error text, never an exception of :func:`run_sweep`.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sys
import time
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from ..core.errors import ConfigError
from .run import FIGURES, META, STATUS_FAILED, empty_figures, run_point
from .spec import Point, SweepSpec

#: The results file in the output directory.
RESULTS_FILE = "results.parquet"
#: Shortest interval between two writes of the results file while a sweep runs [s].
WRITE_EVERY_S = 2.0


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes:
        results: The results file.
        points: Points in the sweep.
        ran: Points run now.
        skipped: Points found finished in the results file (not run again).
        failed: Points with ``status = "failed"`` in the file now.
        wall_s: Wall time of :func:`run_sweep` [s], cluster start-up included.
        workers: Workers of the cluster used.
        errors: The distinct error texts of the failed points and how many points each, most frequent first.
    """

    results: Path
    points: int
    ran: int
    skipped: int
    failed: int
    wall_s: float
    workers: int
    errors: tuple[tuple[str, int], ...] = ()


# --- the results table ------------------------------------------------------------------------------------------
def _input_kind(values: Sequence[Any]) -> str:
    """``"float"``, ``"bool"``, ``"string"`` or ``"json"``: how an input column is stored."""
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "float"
    if all(isinstance(v, str) for v in values):
        return "string"
    return "json"


def _input_value(value: Any, kind: str) -> Any:
    if kind == "float":
        return float(value)
    if kind == "json":
        return json.dumps(value)
    return value


_TYPES = {float: pa.float64(), int: pa.int64(), bool: pa.bool_(), str: pa.string()}
_KIND_TYPES = {"float": pa.float64(), "bool": pa.bool_(), "string": pa.string(), "json": pa.string()}


def schema(spec: SweepSpec, points: Sequence[Point]) -> pa.Schema:
    """The columns of the results: bookkeeping, inputs (typed from the points' values), ``overrides``, figures."""
    meta_types = {"index": pa.int64(), "task_wall_s": pa.float64(), "task_cpu_s": pa.float64()}
    fields = [pa.field(name, meta_types.get(name, pa.string())) for name in META]
    for key in spec.input_keys:
        kind = _input_kind([p.inputs[key] for p in points]) if points else "json"
        fields.append(pa.field(key, _KIND_TYPES[kind], metadata={"kind": kind}))
    fields.append(pa.field("overrides", pa.string()))
    fields += [pa.field(col, _TYPES[kind]) for col, kind in FIGURES]
    names = [f.name for f in fields]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        raise ConfigError(f"sweep input key(s) {clash} clash with result columns; rename the figures", key=clash[0])
    return pa.schema(fields)


def row_of(point: Point, result: Mapping[str, Any], table_schema: pa.Schema) -> dict[str, Any]:
    """The full row of a point: its identity, inputs (stored as :func:`schema` says), overrides and ``result``."""
    row: dict[str, Any] = {"point_id": point.point_id, "index": point.index}
    for key, value in point.inputs.items():
        metadata = table_schema.field(key).metadata or {}
        row[key] = _input_value(value, metadata.get(b"kind", b"json").decode())
    row["overrides"] = json.dumps(dict(point.overrides), sort_keys=True)
    row.update(result)
    return row


def failed_result(error: str, detail: str | None = None) -> dict[str, Any]:
    """The result of a point whose task did not return (``status = "failed"``, figures ``None``)."""
    return {
        "status": STATUS_FAILED,
        "error": error,
        "traceback": detail,
        "task_wall_s": None,
        "task_cpu_s": None,
        "worker": None,
        **empty_figures(),
    }


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results file (``[]`` if there is none).

    Raises:
        ConfigError: the file exists but is not a sweep's results (no ``point_id`` column) or unreadable.
    """
    p = Path(path)
    if not p.exists():
        return []
    try:
        table = pq.read_table(p)
    except (OSError, pa.ArrowException) as exc:
        raise ConfigError(f"{p}: cannot read the results: {exc}") from exc
    if "point_id" not in table.column_names:
        raise ConfigError(f"{p}: not the results of a sweep (no point_id column)")
    rows: list[dict[str, Any]] = table.to_pylist()
    return rows


def write_results(path: Path, rows: Sequence[Mapping[str, Any]], table_schema: pa.Schema) -> None:
    """Write ``rows`` (sorted by ``index``) to ``path`` atomically (a temporary file, then renamed)."""
    ordered = sorted(rows, key=lambda r: r["index"])
    table = pa.Table.from_pylist([{f.name: r.get(f.name) for f in table_schema} for r in ordered], schema=table_schema)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


# --- the cluster ------------------------------------------------------------------------------------------------
@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, *, timeout_s: float = 20.0) -> Iterator[Any]:
    """A ``distributed.Client``: to ``scheduler`` if given, else to a new ``LocalCluster`` of ``workers``
    processes (default: one per core) with one thread each, on 127.0.0.1 (the HTTP server too); closed on exit.
    ``timeout_s`` [s]: how long to try to reach ``scheduler``.

    Raises:
        ConfigError: ``workers`` < 1, or the scheduler cannot be reached.
    """
    from distributed import Client, LocalCluster  # here: importing distributed costs ~0.5 s

    if scheduler is not None:
        if workers is not None:
            raise ConfigError("--workers applies to the local cluster only, not with --scheduler", key="--workers")
        try:
            client = Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect: {exc}", key="--scheduler") from exc
        try:
            yield client
        finally:
            client.close()
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"--workers must be an integer >= 1, got {workers!r}", key="--workers")
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        # the scheduler's HTTP server (health, metrics; the dashboard only if bokeh is installed) on loopback,
        # on a free port: distributed's default 8787 would clash with another cluster on the machine
        dashboard_address="127.0.0.1:0",
        silence_logs=logging.CRITICAL,  # a failing task is a row; shutdown heartbeats are not errors
    )
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _task_key(spec: SweepSpec, point: Point) -> str:
    return f"sea-hri-{spec.name}-{point.point_id}"


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    retry_failed: bool = False,
    client: Any = None,
) -> SweepReport:
    """Run the points of ``spec`` not yet in ``out_dir/results.parquet``, one Dask task each.

    Args:
        spec: The sweep.
        out_dir: Output directory (created); holds ``results.parquet`` and a copy of the sweep file.
        workers: Processes of the local cluster (default: one per core).
        scheduler: Address of an existing scheduler (``tcp://HOST:PORT``) instead of a local cluster.
        progress: A progress bar (default: when stderr is a terminal).
        retry_failed: Run again the points recorded as failed.
        client: An existing ``distributed.Client`` to use (then ``workers`` and ``scheduler`` are ignored).

    Raises:
        ConfigError: the directory holds results of points that are not in this sweep (another sweep,
            or this one edited), or the cluster cannot be made / reached.
    """
    start = time.perf_counter()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create the output directory: {exc}", key="--out") from exc
    results_path = out / RESULTS_FILE
    points = spec.points()
    table_schema = schema(spec, points)
    by_id = {p.point_id: p for p in points}
    rows = {r["point_id"]: r for r in read_results(results_path)}
    foreign = sorted(set(rows) - set(by_id))
    if foreign:
        raise ConfigError(
            f"{results_path} holds {len(foreign)} result(s) of points not in the sweep {spec.name!r} "
            f"(another sweep, or the sweep or its base scenario edited); use another --out",
            key="--out",
        )
    todo = [
        p for p in points if p.point_id not in rows or (retry_failed and rows[p.point_id]["status"] == STATUS_FAILED)
    ]
    skipped = len(points) - len(todo)
    if spec.path is not None and spec.path.is_file():
        target = out / "sweep.toml"
        if not target.exists() or target.resolve() != spec.path.resolve():
            shutil.copyfile(spec.path, target)
    n_workers = 0
    if todo:
        if progress is None:
            progress = sys.stderr.isatty()
        if client is not None:
            n_workers = _submit_all(client, spec, todo, rows, table_schema, results_path, bool(progress))
        else:
            with dask_client(workers, scheduler) as own:
                n_workers = _submit_all(own, spec, todo, rows, table_schema, results_path, bool(progress))
    write_results(results_path, list(rows.values()), table_schema)
    errors = Counter(str(r["error"]) for r in rows.values() if r["status"] == STATUS_FAILED)
    return SweepReport(
        results_path,
        len(points),
        len(todo),
        skipped,
        sum(errors.values()),
        time.perf_counter() - start,
        n_workers,
        tuple(errors.most_common()),
    )


def _submit_all(
    client: Any,
    spec: SweepSpec,
    todo: Sequence[Point],
    rows: dict[str, dict[str, Any]],
    table_schema: pa.Schema,
    results_path: Path,
    progress: bool,
) -> int:
    """Submit ``todo``, collect the rows into ``rows`` as they finish, write the file now and then; the
    number of workers."""
    from distributed import as_completed

    base_doc, base_path = dict(spec.base_doc), str(spec.base_path)
    futures = {
        client.submit(run_point, base_doc, base_path, dict(p.overrides), key=_task_key(spec, p), pure=False): p
        for p in todo
    }
    last_write = time.perf_counter()
    bar = tqdm(total=len(todo), desc=spec.name, unit="run", disable=not progress, dynamic_ncols=True)
    try:
        for future in as_completed(futures):
            point = futures[future]
            if future.status == "finished":
                result = future.result()
            else:  # the task itself failed (a lost worker, an import error on a remote worker, ...)
                exc = future.exception()
                result = failed_result(f"{type(exc).__name__}: {exc}", "the Dask task failed; not run_point's error")
            rows[point.point_id] = row_of(point, result, table_schema)
            bar.update(1)
            if result["status"] == STATUS_FAILED:
                bar.set_postfix_str(f"failed: {sum(r['status'] == STATUS_FAILED for r in rows.values())}")
            if time.perf_counter() - last_write >= WRITE_EVERY_S:
                write_results(results_path, list(rows.values()), table_schema)
                last_write = time.perf_counter()
    finally:
        bar.close()
        for future in futures:
            future.cancel()
        write_results(results_path, list(rows.values()), table_schema)
    return len(client.scheduler_info().get("workers", {}))
