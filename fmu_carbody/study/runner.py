"""Comfort studies: a :class:`StudySpec` run by the engine into a results folder
(docs/design.md §8).

Besides the engine's files (:mod:`fmu_carbody.study.engine`) a study folder holds

    study.json    the study: kind, design, factors, positions, indices, fingerprint
    design.csv    every design point: number, block (Sobol), factor values
    sobol.csv     first-order and total Sobol indices with bootstrap intervals (design sobol)

and the plots of :func:`fmu_carbody.study.plots.plot_study`.
"""

from __future__ import annotations

import csv
import functools
import io
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_write
from . import designs
from .engine import SERIAL, RunSummary, map_points, read_results
from .evaluate import PointEvaluator
from .spec import StudySpec, load_spec

__all__ = ["run_study", "sobol_table"]

_COLUMNS = ("position_m", "index", "value")


def _analytic_chunk(evaluator: PointEvaluator, points: Sequence[Mapping[str, Any]]) -> list:
    return evaluator.analytic(points)


def _cosim_point(evaluator: PointEvaluator, point: Mapping[str, Any]) -> Any:
    return evaluator.cosimulate(point)


def _write_text(path: Path, text: str) -> None:
    with atomic_write(path) as fh:
        fh.write(text)


def _study_doc(spec: StudySpec) -> dict[str, Any]:
    return {
        "name": spec.name,
        "kind": spec.kind,
        "method": spec.method if spec.kind == "analytic" else None,
        "design": spec.design,
        "samples": spec.samples,
        "seed": spec.seed,
        "factors": [f.describe() for f in spec.factors],
        "positions_m": list(spec.positions),
        "indices": list(spec.indices),
        "points": len(spec.points),
        "fingerprint": spec.fingerprint(),
        "source": spec.source,
    }


def _design_csv(spec: StudySpec) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["point", "block", *spec.factor_names])
    for i, p in enumerate(spec.points):
        w.writerow([i, spec.blocks[i] if spec.blocks else "", *(p[n] for n in spec.factor_names)])
    return buf.getvalue()


def run_study(
    spec: StudySpec | str | Path,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    log: Callable[[str], None] | None = None,
    retry_failed: bool = False,
) -> RunSummary:
    """Run a study into ``out_dir`` (or resume it there).

    Parameters
    ----------
    spec : StudySpec, str or Path
        The study, or its TOML file (:func:`fmu_carbody.study.load_spec`).
    out_dir : path
        Results folder; rerunning the same study into it computes only the missing points,
        and a folder that holds another study is refused.
    scheduler : str, optional
        None: a new :class:`dask.distributed.LocalCluster`; ``"tcp://host:port"``: a running
        cluster; ``"serial"``: this process, without Dask.
    workers : int, optional
        Worker processes of the new LocalCluster (default: one per core).
    progress : bool or None
        tqdm bar on stderr (None: only on a terminal).
    log : callable, optional
        Receives status lines (default: print).
    retry_failed : bool
        Evaluate again the points whose failure the folder records (default: a rerun keeps
        them; docs/design.md §8.3).

    Returns
    -------
    RunSummary
        Counts of computed, skipped and failed points. Analytic points are evaluated in
        chunks of ``study.chunk_size`` by one batched call each; co-simulations one per task.
    """
    if not isinstance(spec, StudySpec):
        spec = load_spec(spec)
    out = Path(out_dir)
    evaluator = spec.evaluator()
    if spec.kind == "analytic":
        fn = functools.partial(_analytic_chunk, evaluator)
        batched, chunk = True, spec.chunk_size
    else:
        fn = functools.partial(_cosim_point, evaluator)
        batched, chunk = False, None
        if scheduler is None or scheduler == SERIAL:
            _prepare_fmus(spec, log)
    summary = map_points(
        fn,
        spec.points,
        out,
        batched=batched,
        chunk_size=chunk,
        scheduler=scheduler,
        workers=workers,
        progress=progress,
        fingerprint=spec.fingerprint(),
        columns=_COLUMNS,
        manifest={"study": spec.name},
        log=log,
        before=lambda: _write_study_files(spec, out),
        retry_failed=retry_failed,
    )
    if summary.complete and spec.design == "sobol":
        if summary.failed:
            (log or print)(
                f"no Sobol indices: {summary.failed} points failed, and the estimators need "
                "every point of the Saltelli design"
            )
        else:
            _write_text(out / "sobol.csv", sobol_table(spec, read_results(out)))
    return summary


def _write_study_files(spec: StudySpec, out: Path) -> None:
    if not (out / "study.json").exists():
        _write_text(out / "study.json", json.dumps(_study_doc(spec), indent=2) + "\n")
    if not (out / "design.csv").exists():
        _write_text(out / "design.csv", _design_csv(spec))


def _prepare_fmus(spec: StudySpec, log: Callable[[str], None] | None) -> None:
    """Build the FMUs of the study's points once here, so that local workers find them in the
    cache instead of building them side by side: the default FMU, or the carbody build of
    each distinct carbody description (cached by its digest; a factor that changes the
    description, such as an equipment or EI factor, needs one build per value, one that is an
    FMU parameter none; docs/design.md §8.3)."""
    from ..fmu import ensure_fmu

    carbodies = {}
    for point in spec.points:
        cb = spec.resolve(point)["params"].carbody
        carbodies.setdefault(None if cb is None else cb.digest(), cb)
    n = len(carbodies)
    what = "the vehicle FMU" if n == 1 else f"{n} vehicle FMUs (one per carbody description)"
    (log or print)(f"Preparing {what} (built once, then cached) ...")
    for cb in carbodies.values():
        ensure_fmu(carbody=cb)  # the host's FMU of each point (docs/design.md §6.5, §7.6)


def sobol_table(spec: StudySpec, table: Any) -> str:
    """CSV of the Sobol indices of every index × position: columns ``index``,
    ``position_m``, ``factor``, ``S1``, ``S1_low``, ``S1_high``, ``ST``, ``ST_low``,
    ``ST_high`` (95 % bootstrap intervals)."""
    data = table.to_pydict()
    n, d = spec.samples, len(spec.factors)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        ["index", "position_m", "factor", "S1", "S1_low", "S1_high", "ST", "ST_low", "ST_high"]
    )
    for name in spec.indices:
        for x in spec.positions:
            values = np.full(len(spec.points), np.nan)
            for pt, ix, pos, v in zip(
                data["point"], data["index"], data["position_m"], data["value"], strict=True
            ):
                if ix == name and pos == x and v is not None:
                    values[pt] = v
            res = designs.sobol_indices(values, n, d)
            for k, f in enumerate(spec.factors):
                w.writerow(
                    [
                        name,
                        x,
                        f.name,
                        *(
                            f"{v:.6g}"
                            for v in (
                                res.first[k],
                                res.first_low[k],
                                res.first_high[k],
                                res.total[k],
                                res.total_low[k],
                                res.total_high[k],
                            )
                        ),
                    ]
                )
    return buf.getvalue()
