"""Sweeps on Dask: families of co-simulations through the FMUs, from a laptop to a cluster.

The paper's claims are about families of runs: the accuracy ``sup |sigma^(j)| ~ tau^(r-j)``
against tau, convergence from a region of initial conditions, insensitivity to disturbances
that keep condition (2). A sweep is the cartesian product of ``--grid NAME=V1,V2,...`` values
times ``--samples N`` Monte Carlo draws (uniform in ``[LOW, HIGH]`` for each
``--perturb NAME=LOW:HIGH``, seeded by ``--seed``); every point is one co-simulation through the
FMUs (:class:`hosm.master.Cosimulation`) on a Dask worker that instantiated them once and
resets them between points, or with ``--isolate`` in a child process of its own.

Where the points run, the results file ``OUT/results.jsonl`` (its fields, the points' stable
ids, ``--resume``), what *converged* means and the figures a sweep writes: the documentation's
"Sweeps on Dask" page (docs/guides/sweeps.md). The work is split into :mod:`hosm.sweep.plan`
(grids, draws, ids), :mod:`hosm.sweep.points` (a point on a worker: warm or isolated),
:mod:`hosm.sweep.warm` (the worker plugin that keeps the FMUs), :mod:`hosm.sweep.execute`
(Dask, the chunks, worker deaths), :mod:`hosm.sweep.results` (the results file) and
:mod:`hosm.sweep.analysis` (slopes, Monte Carlo, figures).

References
----------
A. Levant, "Universal single-input-single-output (SISO) sliding-mode controllers with
finite-time convergence", IEEE Trans. Automat. Contr. 46(9):1447-1451, 2001 (the accuracy
``tau^(r-j)`` of the r-sliding controllers with sampling step tau, Section IV).
"""
from pathlib import Path


# the API of ``from hosm import sweep`` (the CLI, the tests, the benchmarks)
from .analysis import (format_monte_carlo, format_rows, format_slopes, loglog_figure,
                       monte_carlo, tau_slopes, write_outputs)
from .execute import SweepReport, connect, describe, run_sweep
from .plan import (CONTROLLER_MODEL, DEFAULT_CONVERGED_BELOW, RESULTS, Plan, Point,
                   SchedulerError, SweepError, gain_notes, parse_grid, parse_perturb, plan,
                   point_id)
from .points import PointRunner, job, run_point, run_point_process, spec
from .results import ResultsFile, Rows

__all__ = ["CONTROLLER_MODEL", "DEFAULT_CONVERGED_BELOW", "RESULTS", "Plan",
           "Point", "PointRunner", "ResultsFile", "Rows", "SchedulerError", "SweepError",
           "SweepReport", "connect", "describe", "format_monte_carlo", "format_rows",
           "format_slopes", "gain_notes", "job", "loglog_figure", "main", "monte_carlo",
           "parse_grid", "parse_perturb", "plan", "point_id", "run_point", "run_point_process",
           "run_sweep", "spec", "tau_slopes", "write_outputs"]


# --- the command -------------------------------------------------------------------------

def main(scenario, grid=(), samples=0, perturb=(), seed=0, converged_below=None, out=None,
         scheduler=None, workers=None, connect_timeout=10.0, build_dir=None, resume=False,
         timeout=None, quiet=False, backend="python", table_rows=40, fmi=2, sets=(),
         isolate=False):
    """``hosm sweep``: plan (:func:`plan`), run on Dask (:func:`run_sweep`), print the table
    and the figures of merit, write the figures. Returns the exit status: 0 when every point
    ran ok, 1 when some failed.

    Parameters
    ----------
    scenario, grid, samples, perturb, seed, converged_below, sets
        As for :func:`plan`.
    out : str or Path, optional
        Output folder (default ``out/sweep-<scenario>``).
    scheduler, workers, connect_timeout, build_dir, resume, timeout, quiet, backend
        As for :func:`run_sweep`.
    table_rows : int
        Print at most this many rows of the table.
    fmi : int
        The FMUs' FMI version (as for :func:`run_sweep`).
    isolate : bool
        Each point in a child process of its worker (as for :func:`run_sweep`).
    """
    p = plan(scenario, grid=grid, samples=samples, perturb=perturb, seed=seed,
             converged_below=converged_below, sets=sets)
    for line in gain_notes(p):
        print(line, flush=True)
    out = Path(out or Path("out") / f"sweep-{p.scenario.name}")
    report = run_sweep(p, out, scheduler=scheduler, workers=workers,
                       connect_timeout=connect_timeout, build_dir=build_dir, resume=resume,
                       timeout=timeout, quiet=quiet, backend=backend, fmi=fmi,
                       isolate=isolate)
    rows = report.rows
    ok = sum(map(rows.is_ok, rows))
    where = f" on {report.cluster}" if report.cluster else ""
    from ..progress import plural
    print(f"{p.scenario.name} sweep: {plural(len(p.points), 'point')}, "
          f"{len(report.executed)} run now"
          f"{where} in {report.seconds:.1f} s, {len(report.skipped)} already in "
          f"{out / RESULTS}; {ok} ok, {len(rows) - ok} failed")
    print(format_rows(p, rows, limit=table_rows))
    if p.is_tau_sweep:
        print(format_slopes(tau_slopes(p, rows)))
    if p.is_monte_carlo:
        print(format_monte_carlo(p, monte_carlo(p, rows)))
    paths = write_outputs(report)
    print(f"wrote {out / RESULTS}, " + ", ".join(x.name for x in paths))
    return 0 if ok == len(p.points) else 1
