"""The study engine: map a pure function over design points on a Dask cluster, with chunking,
progress, incremental results, resume and fault tolerance (docs/design.md §8.3).

:func:`map_points` is the general tool; :func:`fmu_carbody.study.run_study` uses it for
comfort studies, and any pure per-point function can use it too (e.g. a robustness sampler
``params -> margins``).

Results folder::

    manifest.json          fingerprint of the job and the number of points
    parts/part-F-L.parquet one file per completed task (points F…L), written atomically
    results.csv            every part, one table, written when the job is complete
    summary.json           counts of the last run

* **Cluster**: ``scheduler=None`` starts a :class:`dask.distributed.LocalCluster` of worker
  processes (one per core, one thread each); ``"tcp://host:port"`` uses a running cluster;
  ``"serial"`` evaluates in this process without Dask (same chunks, same files).
* **Tasks**: ``batched=True`` sends ``chunk_size`` points per task to ``fn(points)``; otherwise
  one point per task to ``fn(point)``.
* **Results**: the client writes one Parquet part per completed task (temporary file, then
  rename: an interruption leaves complete parts only); numbers are float64 (the point number
  int64), so parts of integer and float values of one factor merge. A part is the unit of
  resume: a rerun into the same folder skips every point found in a part, and refuses a folder
  that holds another job (a different fingerprint, :mod:`fmu_carbody.study.identity`).
* **Faults**: Dask reruns the tasks of a worker that dies (up to
  ``distributed.scheduler.allowed-failures`` times); a task that still fails, and every point
  whose function raises, is recorded with its error and counted, and the others go on. Each
  completed task is written once, so no point is lost or duplicated. A rerun keeps recorded
  failures; ``retry_failed=True`` evaluates them again (their rows are removed from the parts
  first) and the summary says which were retried and how they ended.
"""

from __future__ import annotations

import contextlib
import json
import logging
import numbers
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..atomic import atomic_write
from .evaluate import PointFailure
from .identity import job_fingerprint

__all__ = ["SERIAL", "RunSummary", "local_cluster", "map_points", "read_results"]

#: ``scheduler`` value that evaluates in this process, without Dask.
SERIAL = "serial"
MANIFEST = "manifest.json"
PARTS = "parts"
_SHOWN_ERRORS = 5


@dataclass
class RunSummary:
    """What one run of :func:`map_points` did.

    Attributes
    ----------
    out_dir : Path
    total : int
        Points of the job.
    skipped : int
        Points already complete before this run (resume).
    computed : int
        Points evaluated in this run, failed ones included.
    failed : int
        Points of the whole table that failed (recorded with their error).
    interrupted : bool
        The run stopped early (Ctrl-C); rerun to complete it.
    seconds : float
        Wall time of the evaluation (from the cluster being up to the last part).
    errors : list of (int, str)
        The first failures: point number and error.
    dashboard : str or None
        The Dask dashboard of the cluster used.
    retried : list of int
        Points that had failed before and were evaluated again (``retry_failed``).
    recovered, failed_again : list of int
        Those of them that succeeded this time, and those that failed again (the rest were
        not reached: interrupted).
    """

    out_dir: Path
    total: int
    skipped: int = 0
    computed: int = 0
    failed: int = 0
    interrupted: bool = False
    seconds: float = 0.0
    errors: list[tuple[int, str]] = field(default_factory=list)
    dashboard: str | None = None
    retried: list[int] = field(default_factory=list)
    recovered: list[int] = field(default_factory=list)
    failed_again: list[int] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        """Every point has a result (or a recorded failure)."""
        return self.skipped + self.computed == self.total

    def text(self) -> str:
        """One paragraph for the terminal."""
        state = "interrupted" if self.interrupted else ("complete" if self.complete else "partial")
        rate = self.computed / self.seconds if self.seconds > 0 else 0.0
        lines = [
            f"{self.total} points: {self.computed} computed in this run ({rate:.0f} points/s), "
            f"{self.skipped} already done, {self.failed} failed; {state}. Results in "
            f"{self.out_dir}"
        ]
        if self.retried:
            lines.append(self._retry_text())
        for i, err in self.errors:
            lines.append(f"  point {i} failed: {err}")
        if self.failed > len(self.errors):
            lines.append(f"  ... {self.failed - len(self.errors)} more (see the 'error' column)")
        if self.failed and not self.retried:
            lines.append(
                "  failed points are kept on a rerun; retry them with --retry-failed "
                "(map_points/run_study: retry_failed=True)"
            )
        return "\n".join(lines)

    def _retry_text(self) -> str:
        """Which failed points were retried and how they ended."""
        parts = [f"{len(self.recovered)} now succeed{_ids(self.recovered)}"]
        if self.failed_again:
            parts.append(f"{len(self.failed_again)} failed again{_ids(self.failed_again)}")
        pending = len(self.retried) - len(self.recovered) - len(self.failed_again)
        if pending:
            parts.append(f"{pending} not evaluated (interrupted; rerun to evaluate them)")
        head = f"  retried {len(self.retried)} failed points{_ids(self.retried)}: "
        return head + ", ".join(parts)


def _ids(ids: Sequence[int], shown: int = 10) -> str:
    """`` (points 3, 7, ...)`` for a summary line; empty for none."""
    if not ids:
        return ""
    more = f", ... {len(ids) - shown} more" if len(ids) > shown else ""
    return f" (points {', '.join(str(i) for i in list(ids)[:shown])}{more})"


# ---------------------------------------------------------------------------- tasks
def _normalise(result: Any) -> list[dict[str, Any]] | PointFailure:
    if isinstance(result, PointFailure):
        return result
    if isinstance(result, Mapping):
        return [{"output": str(k), "value": float(v)} for k, v in result.items()]
    rows = list(result)
    if not all(isinstance(r, Mapping) for r in rows):
        raise TypeError("a point's result must be a mapping or a list of row mappings")
    return [dict(r) for r in rows]


def _run_task(
    fn: Callable, batched: bool, ids: Sequence[int], points: Sequence[Mapping[str, Any]]
) -> list[tuple[int, list[dict[str, Any]] | PointFailure]]:
    """One task: ``fn`` over its points, every failure caught and recorded per point."""
    if batched:
        try:
            results = list(fn(points))
            if len(results) != len(points):
                raise ValueError(f"returned {len(results)} results for {len(points)} points")
        except Exception as exc:  # the whole chunk: record it on every point
            results = [PointFailure.of(exc)] * len(points)
    else:
        results = []
        for p in points:
            try:
                results.append(fn(p))
            except Exception as exc:  # recorded with the point
                results.append(PointFailure.of(exc))
    out = []
    for i, r in zip(ids, results, strict=True):
        try:
            out.append((i, _normalise(r)))
        except (TypeError, ValueError) as exc:
            out.append((i, PointFailure.of(exc)))
    return out


# ---------------------------------------------------------------------------- files
def _open_folder(
    out_dir: Path,
    fingerprint: str,
    total: int,
    extra: Mapping[str, Any],
    log: Callable[[str], None],
) -> None:
    """Create the folder and its manifest, or check that it holds this job."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / PARTS).mkdir(exist_ok=True)
    path = out_dir / MANIFEST
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path}: unreadable manifest ({exc}); use another folder") from None
        if old.get("fingerprint") == fingerprint and old.get("fmu_carbody_version") != __version__:
            log(
                f"note: {out_dir} was started with fmu_carbody {old.get('fmu_carbody_version')}; "
                f"this is {__version__}: the points computed now come from this version"
            )
        if old.get("fingerprint") != fingerprint:
            raise ValueError(
                f"{out_dir} holds the results of a different study (fingerprint "
                f"{str(old.get('fingerprint'))[:12]}…, this one {fingerprint[:12]}…): choose "
                "another output folder, or delete this one to start afresh"
            )
        return
    doc = {
        "fingerprint": fingerprint,
        "points": total,
        "fmu_carbody_version": __version__,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        **extra,
    }
    with atomic_write(path) as fh:
        json.dump(doc, fh, indent=2)


def _part_files(out_dir: Path) -> list[Path]:
    return sorted(p for p in (out_dir / PARTS).glob("part-*.parquet"))


def _done_points(out_dir: Path) -> tuple[set[int], dict[int, str]]:
    """Point numbers found in the parts, and the errors of the failed ones."""
    import pyarrow.parquet as pq

    done: set[int] = set()
    errors: dict[int, str] = {}
    for path in _part_files(out_dir):
        table = pq.read_table(path, columns=["point", "error"])
        ids = table.column("point").to_pylist()
        errs = table.column("error").to_pylist()
        done.update(ids)
        errors.update({i: e for i, e in zip(ids, errs, strict=True) if e is not None})
    return done, errors


def _write_part(
    out_dir: Path,
    results: list[tuple[int, list[dict[str, Any]] | PointFailure]],
    points: Sequence[Mapping[str, Any]],
    columns: Sequence[str],
) -> Path:
    """One Parquet part: a row per result row, with the point number and its factor values."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows: list[dict[str, Any]] = []
    for i, res in results:
        head = {"point": i, **points[i]}
        if isinstance(res, PointFailure):
            rows.append({**head, "error": res.error})
        else:
            rows.extend({**head, **r, "error": None} for r in res)
    names = ["point", *points[results[0][0]].keys()]
    names += [c for c in columns if c not in names]
    for r in rows:
        names += [k for k in r if k not in names and k != "error"]
    names.append("error")
    table = pa.table({n: _column(n, [r.get(n) for r in rows]) for n in names})
    ids = sorted(i for i, _ in results)
    path = out_dir / PARTS / f"part-{ids[0]:07d}-{ids[-1]:07d}.parquet"
    k = 1
    while path.exists():  # a retried point's range may name a part that is still there
        path = out_dir / PARTS / f"part-{ids[0]:07d}-{ids[-1]:07d}-{k}.parquet"
        k += 1
    with atomic_write(path, "wb") as fh:
        pq.write_table(table, fh)
    return path


def _column(name: str, values: list[Any]) -> Any:
    """One column of a part: the error as text; numbers (not booleans) as float64, so that a
    factor of integer and float values has one type in every part (docs/design.md §8.3) —
    unless an integer is beyond 2^53 (not exact as a double), or the point number."""
    import pyarrow as pa

    if name == "error":
        return pa.array(values, type=pa.string())
    present = [v for v in values if v is not None]
    # numbers.Real: Python and numpy numbers; bool is one too, numpy's bool_ is not.
    numeric = bool(present) and all(
        isinstance(v, numbers.Real) and not isinstance(v, bool) for v in present
    )
    exact = all(abs(v) <= 2**53 for v in present if isinstance(v, numbers.Integral))
    if name != "point" and numeric and exact:
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    return pa.array(values)


def _drop_points(out_dir: Path, ids: set[int]) -> None:
    """Remove the rows of the points ``ids`` from the parts (each part rewritten atomically;
    one left empty is deleted), so that they count as not done."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    wanted = pa.array(sorted(ids), type=pa.int64())
    for path in _part_files(out_dir):
        points = pq.read_table(path, columns=["point"]).column("point")
        hit = pc.is_in(points.cast(pa.int64()), value_set=wanted)
        if not pc.any(hit).as_py():
            continue
        table = pq.read_table(path).filter(pc.invert(hit))
        if table.num_rows == 0:
            path.unlink()
            continue
        with atomic_write(path, "wb") as fh:
            pq.write_table(table, fh)


def _forget_failures(out_dir: Path, done: set[int], errors: dict[int, str], total: int) -> list:
    """``retry_failed``: the failed points of the job, their rows removed from the parts and
    from ``done`` and ``errors`` (a crash after this leaves them missing: any rerun computes
    them)."""
    failed = sorted(i for i in errors if i < total)
    if failed:
        _drop_points(out_dir, set(failed))
        done.difference_update(failed)
        for i in failed:
            del errors[i]
    return failed


def read_results(out_dir: str | Path) -> Any:
    """Every completed part of a results folder as one :class:`pyarrow.Table`, sorted by
    point (then in each point's row order)."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    parts = _part_files(Path(out_dir))
    if not parts:
        raise ValueError(f"{out_dir}: no results (no parts/part-*.parquet)")
    # "permissive": parts written before numbers were float64 may hold int64 and double
    # columns of one factor (docs/design.md §8.3).
    table = pa.concat_tables([pq.read_table(p) for p in parts], promote_options="permissive")
    order = pc.sort_indices(table, sort_keys=[("point", "ascending")])
    return table.take(order)


def export_csv(out_dir: str | Path, name: str = "results.csv") -> Path:
    """Write the whole table as CSV next to the parts (atomically); returns its path."""
    import pyarrow.csv as pcsv

    path = Path(out_dir) / name
    table = read_results(out_dir)
    with atomic_write(path, "wb") as fh:
        pcsv.write_csv(table, fh)
    return path


# ---------------------------------------------------------------------------- cluster
def _worker_plugin_base() -> type:
    from dask.distributed import WorkerPlugin

    return WorkerPlugin


class _NoHeartbeatTraceback(logging.Filter):
    """Drops the worker's "Failed to communicate with scheduler during heartbeat" record: on a
    loaded machine a heartbeat can be in flight when the cluster closes its scheduler, and
    the worker logs the closed stream as an ERROR with a traceback. A worker that really lost
    its scheduler is closed by its nanny, and the client retries its tasks (docs/design.md
    §8.3); the record adds nothing but a traceback at exit."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "during heartbeat" not in record.getMessage()


class _LeaveInterruptToClient(_worker_plugin_base()):  # type: ignore[misc]
    """Ctrl-C in a terminal reaches the whole process group: the local workers ignore it and
    leave it to the client, which cancels the tasks and closes the cluster (no worker
    tracebacks, no half-written results). Also installs :class:`_NoHeartbeatTraceback`."""

    name = "fmu-carbody-leave-interrupt-to-client"

    def setup(self, worker: Any) -> None:
        import signal
        import threading

        logging.getLogger("distributed.worker").addFilter(_NoHeartbeatTraceback())
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def local_cluster(workers: int | None = None, **options: Any) -> Any:
    """A :class:`dask.distributed.LocalCluster` as studies use it: ``workers`` worker
    processes (default one per core) of one thread each, quiet logs; ``options`` go to
    LocalCluster (e.g. ``dashboard_address=":0"`` for a free port)."""
    from dask.distributed import LocalCluster

    settings = {
        "n_workers": workers or os.cpu_count() or 1,
        "threads_per_worker": 1,
        "processes": True,
        "silence_logs": logging.ERROR,
        **options,
    }
    return LocalCluster(**settings)


@contextlib.contextmanager
def cluster_client(
    scheduler: str | None = None,
    workers: int | None = None,
    log: Callable[[str], None] = print,
) -> Iterator:
    """A Dask client, as studies use it: of a new LocalCluster (``scheduler`` None, ``workers``
    processes, default one per core) or of the running scheduler at ``scheduler``
    (``tcp://host:port``). Logs the cluster's size and dashboard; the workers leave Ctrl-C
    to the client; closes the client (and a cluster it started) on exit."""
    from dask.distributed import Client

    if scheduler is None:
        try:
            cluster = local_cluster(workers)
        except RuntimeError as exc:  # e.g. a __main__ that spawned workers cannot import
            raise RuntimeError(
                f"could not start a local Dask cluster ({exc}); from a script, start studies "
                "under `if __name__ == '__main__':` (the workers are spawned processes), or "
                "pass scheduler='serial'"
            ) from exc
        client = Client(cluster)
        client.register_plugin(_LeaveInterruptToClient())
        n = len(cluster.workers)
        log(f"Dask LocalCluster: {n} worker processes; dashboard {client.dashboard_link}")
    else:
        if workers is not None:
            raise ValueError(
                f"--workers {workers}: sets the size of a new local cluster; a running cluster "
                f"({scheduler}) has the workers its operator started"
            )
        cluster = None
        client = Client(scheduler, timeout="20s")
        n = len(client.scheduler_info().get("workers", {}))
        log(f"Dask cluster {scheduler}: {n} workers; dashboard {client.dashboard_link}")
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()


def map_points(
    fn: Callable,
    points: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    *,
    batched: bool = False,
    chunk_size: int | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    fingerprint: str | None = None,
    columns: Sequence[str] = (),
    manifest: Mapping[str, Any] | None = None,
    log: Callable[[str], None] | None = None,
    before: Callable[[], None] | None = None,
    retry_failed: bool = False,
) -> RunSummary:
    """Evaluate ``fn`` at every point on a Dask cluster and write a tidy results table.

    Parameters
    ----------
    fn : callable
        A pure, picklable function: ``fn(point) -> result`` (``batched=False``) or
        ``fn(points) -> [result, ...]`` (``batched=True``, one result per point, in order).
        A result is a mapping ``{output name: number}`` (rows ``output``, ``value``), a list
        of row mappings (columns of one's own, e.g. ``position_m``, ``index``, ``value``), or
        a :class:`PointFailure`. An exception is recorded as the point's failure.
    points : sequence of mappings
        The points, e.g. ``{"speed_kmh": 200.0, "primary_damping": 3e4}``; their keys become
        columns of the table. A point's number is its index here.
    out_dir : path
        Results folder (module notes); rerunning into it resumes.
    batched : bool
        Send chunks of points to ``fn`` (to amortise task overhead and vectorise).
    chunk_size : int, optional
        Points per task when batched (default: about 4 tasks per worker, 10–1000 points).
    scheduler : str, optional
        None: a new LocalCluster; ``"tcp://host:port"``: a running cluster; ``"serial"``:
        this process, no Dask.
    workers : int, optional
        Worker processes of the new LocalCluster (default: one per core).
    progress : bool or None
        tqdm bar over completed points on stderr: True always, False never, None only on a
        terminal.
    fingerprint : str, optional
        Identity of the job for resume. Default: a SHA-256 of the points and of ``fn`` —
        its module and qualified name, and for a :class:`functools.partial` every bound
        argument, canonically encoded (:mod:`fmu_carbody.study.identity`); a lambda, a
        closure or an argument without an address-free identity is refused unless this is
        given. A folder of another fingerprint is refused.
    columns : sequence of str
        Result columns to place first (after the point's own).
    manifest : mapping, optional
        Extra entries for ``manifest.json``.
    log : callable, optional
        Receives one-line status messages (default: print).
    before : callable, optional
        Called once the folder is known to hold this job, before any evaluation (to write
        files of one's own next to the table).
    retry_failed : bool
        Evaluate again the points whose failure is recorded in the folder (default: a rerun
        keeps them; :attr:`RunSummary.retried` and ``recovered`` say what happened).

    Returns
    -------
    RunSummary

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, after cancelling the outstanding tasks; the parts written so far are
        complete, and a rerun resumes after them.
    ValueError
        If ``out_dir`` holds another job, or ``fn`` cannot be fingerprinted (give
        ``fingerprint``).
    """
    log = log or (lambda msg: print(msg, flush=True))
    out = Path(out_dir)
    points = list(points)
    total = len(points)
    if total == 0:
        raise ValueError("points: nothing to evaluate")
    if chunk_size is not None and (isinstance(chunk_size, bool) or int(chunk_size) < 1):
        raise ValueError(f"chunk_size = {chunk_size!r}: must be a positive integer")
    fp = fingerprint or job_fingerprint(fn, points)
    _open_folder(out, fp, total, manifest or {}, log)
    if before is not None:
        before()
    done, errors, retried = _resume_state(out, total, retry_failed)
    summary = RunSummary(
        out_dir=out, total=total, skipped=len(done & set(range(total))), retried=retried
    )
    todo = [i for i in range(total) if i not in done]
    chunks = _chunks(todo, batched, chunk_size, workers)
    run = _Recorder(out, points, columns, summary, errors, total - len(todo), progress)
    try:
        if not chunks:
            pass
        elif scheduler == SERIAL:
            run.start()
            for ids in chunks:
                run.record(_run_task(fn, batched, ids, [points[i] for i in ids]))
        else:
            _run_on_cluster(
                fn, batched, chunks, points, scheduler, workers, log, run.start, run.record, summary
            )
    except KeyboardInterrupt:
        summary.interrupted = True
        raise
    finally:
        run.finish()
    if summary.complete:
        export_csv(out)
    return summary


def _resume_state(
    out: Path, total: int, retry_failed: bool
) -> tuple[set[int], dict[int, str], list[int]]:
    """What the folder already holds: the points done, their recorded failures (point →
    error) and, with ``retry_failed``, the failed points forgotten to be evaluated again."""
    for stale in (out / PARTS).glob(".part-*.tmp"):  # left by a killed writer
        with contextlib.suppress(OSError):
            stale.unlink()
    done, errors = _done_points(out)
    retried = _forget_failures(out, done, errors, total) if retry_failed else []
    return done, errors, retried


def _chunks(
    todo: list[int], batched: bool, chunk_size: int | None, workers: int | None
) -> list[list[int]]:
    """The tasks: one point each, or (batched) ``chunk_size`` points, by default about four
    tasks per worker of 10 to 1000 points."""
    n_workers = workers or (os.cpu_count() or 1)
    if not batched:
        size = 1
    elif chunk_size is not None:
        size = int(chunk_size)
    else:
        size = min(1000, max(10, -(-len(todo) // (4 * n_workers)) if todo else 1))
    return [todo[k : k + size] for k in range(0, len(todo), size)]


class _Recorder:
    """The state of one :func:`map_points` run: it writes each task's results as a part,
    keeps the failures, the progress bar and the clock, and writes ``summary.json`` at the
    end (:meth:`finish`, also after an interrupt)."""

    def __init__(self, out, points, columns, summary, errors, initial, progress) -> None:
        self.out, self.points, self.columns = out, points, columns
        self.summary, self.errors, self.initial = summary, errors, initial
        self.disable = None if progress is None else not progress
        self.started = time.perf_counter()
        self.bar: Any = None
        self.evaluated: set[int] = set()

    def start(self) -> None:
        """Evaluation begins (the cluster is up): the bar appears and the clock starts."""
        from tqdm import tqdm

        self.started = time.perf_counter()
        self.bar = tqdm(
            total=self.summary.total,
            initial=self.initial,
            unit="pt",
            disable=self.disable,
            leave=False,
            desc="study",
        )

    def record(self, results) -> None:
        """Write one task's ``[(point, result), ...]`` as a part and count it."""
        _write_part(self.out, results, self.points, self.columns)
        self.evaluated.update(i for i, _ in results)
        for i, r in results:
            if isinstance(r, PointFailure):
                self.errors[i] = r.error
        self.summary.computed += len(results)
        self.bar.update(len(results))

    def finish(self) -> None:
        """Close the bar, complete the summary and write ``summary.json``."""
        if self.bar is not None:
            self.bar.close()
        summary, errors, retried = self.summary, self.errors, self.summary.retried
        summary.seconds = time.perf_counter() - self.started
        summary.failed = len(errors)
        summary.errors = sorted(errors.items())[:_SHOWN_ERRORS]
        summary.recovered = [i for i in retried if i in self.evaluated and i not in errors]
        summary.failed_again = [i for i in retried if i in errors]
        doc = {k: v for k, v in summary.__dict__.items() if k != "out_dir"}
        doc["complete"] = summary.complete
        with contextlib.suppress(OSError), atomic_write(self.out / "summary.json") as fh:
            json.dump(doc, fh, indent=2, default=str)


def _run_on_cluster(fn, batched, chunks, points, scheduler, workers, log, start, record, summary):
    from dask.distributed import as_completed

    with cluster_client(scheduler, workers, log) as client:
        summary.dashboard = client.dashboard_link
        start()
        futures = [
            client.submit(_run_task, fn, batched, ids, [points[i] for i in ids], pure=False)
            for ids in chunks
        ]
        chunk_of = {fut.key: ids for fut, ids in zip(futures, chunks, strict=True)}
        try:
            for fut in as_completed(futures):
                try:
                    results = fut.result()
                except Exception as exc:  # e.g. KilledWorker after the allowed retries
                    results = [(i, PointFailure.of(exc)) for i in chunk_of[fut.key]]
                record(results)
        except BaseException:
            with contextlib.suppress(Exception):
                client.cancel(futures)
            raise
