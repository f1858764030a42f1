"""`sparsescan reproduce`, `sparsescan experiment` and `sparsescan report`.

Register in the CLI group with ``main.add_command(reproduce)``, ``main.add_command(experiment)``,
``main.add_command(report)``.
"""

from __future__ import annotations

import os
import sys

import click

from .common import Command

DEFAULT_STORE = "sparsescan-results.sqlite"


def executor_options(function: Command) -> Command:
    """--jobs, --scheduler, --dask-workers, --data-dir and --allow-spec-change."""
    function = click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
                            help="Local worker processes (default: one per core; 1 runs in this process).")(function)
    function = click.option("--scheduler", default=None, metavar="ADDRESS",
                            help="Run on the Dask scheduler at ADDRESS (e.g. tcp://10.0.0.5:8786); workers need "
                                 "sparsescan installed and SPARSESCAN_DATA set.")(function)
    function = click.option("--dask-workers", type=click.IntRange(min=1), default=None, metavar="N",
                            help="Run on a local Dask cluster of N single-threaded workers on 127.0.0.1.")(function)
    function = click.option("--data-dir", type=click.Path(file_okay=False), default=None,
                            help="Middlebury data directory (sets SPARSESCAN_DATA for this run and local workers).")(function)
    function = click.option("--allow-spec-change", is_flag=True,
                            help="Accept a store holding another version of a spec of the same name "
                                 "(finished trials with identical inputs are reused).")(function)
    return function


def _executor(jobs, scheduler, dask_workers):
    from ..experiments.executors import make_executor

    if scheduler is not None and (jobs is not None or dask_workers is not None):
        raise click.UsageError("--scheduler runs on an existing cluster; drop --jobs / --dask-workers")
    if jobs is not None and dask_workers is not None:
        raise click.UsageError("give either --jobs (local processes) or --dask-workers (a local Dask cluster)")
    return make_executor(jobs=jobs, scheduler=scheduler, dask_workers=dask_workers)


def _progress_bar(spec_name: str):
    """A tqdm bar fed by the library's progress callback: counts, rate and ETA on stderr."""
    from tqdm import tqdm

    state = {"bar": None}

    def callback(event):
        bar = state["bar"]
        if bar is None:
            bar = state["bar"] = tqdm(total=event.total, desc=spec_name, unit="trial", file=sys.stderr,
                                      dynamic_ncols=True, disable=None)
            if event.skipped:
                bar.write(f"{spec_name}: {event.skipped} trials already in the store, skipped", file=sys.stderr)
            return
        bar.update(event.done - bar.n)
        if event.failed:
            bar.set_postfix(failed=event.failed)
        if event.error:
            bar.write(f"trial failed: {event.trial.label}: {event.error.splitlines()[0]}", file=sys.stderr)

    def close():
        if state["bar"] is not None:
            state["bar"].close()

    return callback, close


def _run_specs(specs, store, *, jobs, scheduler, dask_workers, allow_spec_change) -> int:
    """Run each spec with a progress bar; returns the number of failed trials."""
    from ..experiments.executors import ExecutorError
    from ..experiments.runner import ExperimentInterrupted, run_experiment
    from ..experiments.spec import SpecError
    from ..experiments.store import ResultStore, StoreError

    failed = 0
    try:
        _executor(jobs, scheduler, dask_workers)  # bad executor options are refused before the store is created
        with ResultStore(store) as opened:
            for spec in specs:
                executor = _executor(jobs, scheduler, dask_workers)
                callback, close = _progress_bar(spec.name)
                try:
                    summary = run_experiment(spec, opened, executor=executor, progress=callback,
                                             allow_spec_change=allow_spec_change)
                finally:
                    close()
                failed += summary.failed
                shared = f", {summary.by_others} by another run" if summary.by_others else ""
                click.echo(f"{spec.name}: {summary.completed} run, {summary.skipped} already stored, "
                           f"{summary.failed} failed{shared}, {summary.wall_s:.1f} s on {summary.executor}", err=True)
    except ExperimentInterrupted as stop:
        s = stop.summary
        click.echo(f"\ninterrupted: {s.spec_name}: {s.completed} trials finished in this run and stored, "
                   f"{s.remaining} remain; rerun the same command to resume.", err=True)
        sys.exit(130)
    except (SpecError, StoreError, ExecutorError, ValueError) as exc:
        raise click.ClickException(str(exc)) from None
    return failed


def _finish(failed: int, store: str) -> None:
    if failed:
        raise click.ClickException(f"{failed} trial(s) failed; their errors are in {store} (table failures, and the "
                                   "report's counts); rerun to retry them")


def _set_data_dir(data_dir) -> None:
    if data_dir is not None:
        os.environ["SPARSESCAN_DATA"] = os.path.abspath(data_dir)


@click.command
@click.argument("name", type=click.Choice(["table1", "table2", "table3", "table4", "table5", "table6", "fig8",
                                           "fig11", "all", "beyond"]))
@click.option("--quick", is_flag=True, help="Few trials, crops and capped iterations: all presets in ~15 min on 2 cores.")
@click.option("--store", type=click.Path(dir_okay=False), default=DEFAULT_STORE, show_default=True,
              help="Results store (SQLite); rerunning skips finished trials.")
@click.option("--unknown", type=click.Choice(["zero", "mask", "both"]), default=None,
              help="Unknown-pixel convention (default per preset: both for table3/fig11, zero otherwise).")
@click.option("--report", "report_dir", type=click.Path(file_okay=False), default=None,
              help="Write the report of the whole store to this directory afterwards.")
@click.option("--size", default=None, metavar="HxW|N",
              help="Resize every ground truth before sampling: HxW, or N for the longer side (default: as shipped).")
@click.option("--resample", type=click.Choice(["bicubic", "bilinear", "nearest"]), default=None,
              help="Resampling kernel of --size (default bicubic, antialiased as MATLAB imresize).")
@click.option("--grid-phase", type=click.Choice(["centred", "origin"]), default=None,
              help="Grid and k-NN pilot grid start: centred (Sec. IV-C, default) or origin (Table V's grid).")
@executor_options
def reproduce(name: str, quick: bool, store: str, unknown: str | None, report_dir: str | None, size: str | None,
              resample: str | None, grid_phase: str | None, jobs: int | None, scheduler: str | None,
              dask_workers: int | None, data_dir: str | None, allow_spec_change: bool) -> None:
    """Reproduce a table or figure of the paper (NAME: table1..table6, fig8, fig11, all; beyond: k-NN
    against [13], not in the paper)."""
    if report_dir is not None:
        check_report_folder(report_dir, option="--report")
    from ..experiments.presets import preset_specs
    from ..experiments.report import table4_comparison
    from ..experiments.report_markdown import comparison_markdown

    _set_data_dir(data_dir)
    policies = None if unknown is None else (("zero", "mask") if unknown == "both" else (unknown,))
    try:
        specs = preset_specs(name, quick=quick, unknown=policies, size=size, resample=resample, grid_phase=grid_phase)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--size/--resample") from None
    if name in ("table4", "all"):
        click.echo(comparison_markdown(table4_comparison()))
    failed = _run_specs(specs, store, jobs=jobs, scheduler=scheduler, dask_workers=dask_workers,
                        allow_spec_change=allow_spec_change) if specs else 0
    if report_dir is not None and specs:
        _write_report(store, report_dir, figures=True, panels=True)
    elif specs:
        click.echo(f"tables and figures: sparsescan report {store} -o DIR", err=True)
    _finish(failed, store)


@click.command
@click.argument("spec_file", type=click.Path(exists=True, dir_okay=False))
@click.option("--store", type=click.Path(dir_okay=False), default=None,
              help="Results store (default: SPEC_FILE with the suffix .sqlite).")
@executor_options
def experiment(spec_file: str, store: str | None, jobs: int | None, scheduler: str | None, dask_workers: int | None,
               data_dir: str | None, allow_spec_change: bool) -> None:
    """Run the experiment declared in SPEC_FILE, a TOML file: scenes x samplers x budgets x
    reconstructors x trials, into a results store that resumes where it stopped.

    A small SPEC_FILE:

    \b
        name = "my-comparison"
        scenes = ["middlebury/2006/Aloe", "synthetic/planes"]
        trials = 4
        budgets = { xi = [0.1, 0.2] }
        [[samplers]]
        name = "grid"
        [[samplers]]
        name = "knn"
        params = { k = 4, neighbourhood = "square" }
        [[reconstructors]]
        method = "l1-tv2"

    Budgets may be xi (sampling ratios) or chi (compression ratios, turned into xi by each
    sampler's memory model). Other keys: seed, unknown ("zero", "mask"), crop ([height, width]
    centred, or [row0, col0, height, width]), bits; a sampler's label, memory_model and budgets;
    a reconstructor's label and options. A sampler's params and a reconstructor's options are the
    fields of its options record (k, neighbourhood, alpha, max_iterations, ...): the options
    `sparsescan run --help` lists, with underscores for dashes. Every error names the field. The
    documentation site's page "Experiments and the result store" describes each one."""
    from ..experiments.spec import SpecError, load_spec

    _set_data_dir(data_dir)
    try:
        spec = load_spec(spec_file)
    except SpecError as exc:
        raise click.ClickException(str(exc)) from None
    store = store or os.path.splitext(spec_file)[0] + ".sqlite"
    failed = _run_specs([spec], store, jobs=jobs, scheduler=scheduler, dask_workers=dask_workers,
                        allow_spec_change=allow_spec_change)
    click.echo(f"results: {store}")
    _finish(failed, store)


def check_report_folder(out_dir: str, *, option: str = "-o/--output") -> None:
    """Refuse, before any work, a report folder :func:`sparsescan.files.check_output_folder`
    refuses (an empty name, a link, a file or device in its place)."""
    from ..files import FileRefusedError, check_output_folder

    try:
        check_output_folder(out_dir, what="the report folder")
    except FileRefusedError as exc:
        raise click.BadParameter(str(exc), param_hint=option) from None


def _write_report(store, out_dir, *, figures, panels):
    from ..experiments.report import write_report
    from ..experiments.spec import SpecError
    from ..experiments.store import StoreError
    check_report_folder(out_dir)
    try:
        summary = write_report(store, out_dir, figures=figures, panels=panels,
                               progress=lambda message: click.echo(message, err=True))
    except (StoreError, SpecError, ValueError) as exc:  # ValueError: a report path that would leave out_dir
        raise click.ClickException(str(exc)) from None
    except OSError as exc:
        raise click.ClickException(f"cannot write the report to {out_dir}: {exc.strerror or exc}") from None
    for name, missing in summary.missing_trials.items():
        if missing:
            click.echo(f"note: {name} is missing {missing} planned trials; its means are partial", err=True)
    click.echo(f"wrote {len(summary.files)} files to {summary.directory}")
    return summary


@click.command
@click.argument("store", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Directory for the Markdown, CSV and PNG files and index.html (one page holding them all).")
@click.option("--no-figures", is_flag=True, help="Tables only.")
@click.option("--no-panels", is_flag=True, help="Skip the Fig. 7/10 panels (they recompute a few trials).")
@click.option("--data-dir", type=click.Path(file_okay=False), default=None, help="Middlebury data (for the panels).")
def report(store: str, out_dir: str, no_figures: bool, no_panels: bool, data_dir: str | None) -> None:
    """Write tables (Markdown, CSV), figures and one self-contained index.html for every spec in
    STORE, beside the paper's values where the paper has them."""
    _set_data_dir(data_dir)
    _write_report(store, out_dir, figures=not no_figures, panels=not no_panels)
