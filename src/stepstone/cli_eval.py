"""``stepstone eval``: a seeded campaign of many trials per terrain × controller, a report.

    stepstone eval --terrain aligned staggered random \\
        --controller heuristic jacobian-library gvmpc --trials 100 --seed S --out DIR
    stepstone eval --resume --out DIR        # continue DIR with its own settings
    stepstone eval --report DIR              # rebuild the tables from DIR's trial files
    stepstone eval --compare A B             # two campaigns' common cells, paired by seed
    stepstone eval --fault push=5 ...        # every trial under a fault (seeded per course)
    stepstone eval --fault-matrix -c gvmpc --trials 50 --out DIR   # one campaign per fault

Its controllers are configured as ``stepstone run`` configures one (the ``configure``
that :func:`register_eval` is given: ``cli_common._configure``, which this layer may not
import itself), so ``--vx``, ``--oracle`` and ``--set`` mean the same here.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperCommand

from stepstone.errors import ConfigError, StepstoneError, check_choice

#: Python field → the option, for error messages.
EVAL_OPTIONS = {
    "duration_s": "--duration",
    "gap_min_m": "--gap-min",
    "gap_max_m": "--gap-max",
    "trials": "--trials",
    "seed": "--seed",
    "n_stones": "--stones",
    "trot.command.vx_mps": "--vx",
    "command.vx_mps": "--vx",
}
#: Options that take several values (``--terrain aligned random``).
MULTI = {
    "--terrain": "--terrain",
    "-t": "--terrain",
    "--controller": "--controller",
    "-c": "--controller",
}
#: The parameters that make a campaign's settings (``--resume`` takes them from DIR).
SETTINGS = ("terrain", "controller", "trials", "seed", "oracle", "vx", "gap_min", "gap_max",
            "stones", "margin", "set_", "duration", "fault")  # fmt: skip


def spread_values(args: list[str]) -> list[str]:
    """``--terrain a b,c`` → ``--terrain a --terrain b --terrain c`` (so a multi-valued
    option takes the words after it, or a comma-separated list)."""
    out: list[str] = []
    i = 0
    while i < len(args):
        token = args[i]
        opt, eq, value = token.partition("=")
        if (opt in MULTI and token.startswith("--")) or token in MULTI:
            values = [value] if eq else []
            while not eq and i + 1 < len(args) and not args[i + 1].startswith("-"):
                i += 1
                values.append(args[i])
            for v in values:
                out += [x for part in v.split(",") if part for x in (MULTI[opt], part)]
            if not values:
                out.append(token)  # the framework says the value is missing
        else:
            out.append(token)
        i += 1
    return out


class _EvalCommand(TyperCommand):
    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        return super().parse_args(ctx, spread_values(list(args)))


Fail = Callable[[StepstoneError, Mapping[str, str]], None]


def register_eval(
    app: typer.Typer,
    configure: Callable[..., tuple[str, Any]],
    fail: Fail,
    interrupted: Callable[[str], None],
) -> None:
    """Add ``eval`` to ``app``; ``configure``, ``fail``, ``interrupted`` are
    ``cli_common._configure``, ``_fail`` and ``_interrupted``."""

    @app.command("eval", cls=_EvalCommand)
    def eval_command(
        ctx: typer.Context,
        terrain: Annotated[
            list[str] | None,
            typer.Option(
                "--terrain", "-t", help="terrain kinds (several: aligned staggered random)"
            ),
        ] = None,
        controller: Annotated[
            list[str] | None,
            typer.Option(
                "--controller",
                "-c",
                help="controllers (several; default heuristic jacobian-library gvmpc)",
            ),
        ] = None,
        trials: Annotated[int, typer.Option(help="trials per cell (terrain × controller)")] = 100,
        seed: Annotated[
            int, typer.Option("--seed", "-s", help="trial i runs course seed S + i")
        ] = 0,
        out: Annotated[str, typer.Option("--out", help="campaign folder")] = "runs/eval",
        workers: Annotated[
            int | None, typer.Option(help="worker processes or Ray actors (default: the cores)")
        ] = None,
        executor: Annotated[str, typer.Option(help="local (process pool) | ray")] = "local",
        address: Annotated[str | None, typer.Option(help="Ray cluster address")] = None,
        resume: Annotated[
            bool, typer.Option("--resume", help="continue --out with the settings it was made with")
        ] = False,
        oracle: Annotated[
            str, typer.Option(help="none | state | map | both: ground truth")
        ] = "none",
        vx: Annotated[float | None, typer.Option(help="forward speed command, m/s")] = None,
        gap_min: Annotated[float, typer.Option(help="smallest gap, m")] = 0.07,
        gap_max: Annotated[float, typer.Option(help="largest gap, m")] = 0.18,
        stones: Annotated[int, typer.Option(help="rows of stones per course")] = 8,
        margin: Annotated[
            float | None, typer.Option(help="edge margin, m (default: each controller's own)")
        ] = None,
        set_: Annotated[
            list[str] | None,
            typer.Option("--set", help="KEY=VALUE field of every controller's configuration"),
        ] = None,
        duration: Annotated[float, typer.Option(help="time limit per trial, simulated s")] = 40.0,
        dry_run: Annotated[
            bool, typer.Option("--dry-run", help="list the cells, seeds and a time estimate")
        ] = False,
        report: Annotated[
            str | None, typer.Option("--report", help="rebuild DIR's report from its trial files")
        ] = None,
        compare: Annotated[
            tuple[str, str] | None,
            typer.Option(
                "--compare",
                help="A B: two campaign folders' common cells side by side, paired by "
                "course seed (McNemar)",
            ),
        ] = None,
        fault: Annotated[
            list[str] | None,
            typer.Option(
                "--fault",
                help="NAME=VALUE fault on every trial (repeatable; `stepstone run --help` "
                "lists them), seeded by the course seed",
            ),
        ] = None,
        fault_matrix: Annotated[
            bool,
            typer.Option(
                "--fault-matrix",
                help="one campaign per fault of the standard matrix (and one without) in "
                "OUT/<fault>/, then OUT/fault_table.md (default: gvmpc on random stones)",
            ),
        ] = False,
        severity: Annotated[
            str, typer.Option(help="fault-matrix cases: moderate | severe | all")
        ] = "all",
    ) -> None:
        """Run a seeded campaign (resumable; local pool or Ray) and write its report:
        trials.jsonl, table.md, table.csv (Wilson intervals, McNemar), summary.json, plots.png."""
        from stepstone.parallel import EXECUTORS, one_blas_thread

        one_blas_thread()  # before numpy loads: in-process trials then match the pool's
        from stepstone.experiments.campaign_report import write_report
        from stepstone.experiments.campaign_spec import (
            DEFAULT_CONTROLLERS,
            DEFAULT_TERRAINS,
            CampaignSettings,
            build_spec,
        )  # fmt: skip

        try:
            if compare is not None:
                from stepstone.experiments.campaign_compare import compare_campaigns

                for line in compare_campaigns(*compare):
                    typer.echo(line)
                return
            if report is not None:
                from stepstone.experiments.fault_table import (
                    is_fault_matrix,
                    matrix_cases,
                    write_fault_table,
                )

                if is_fault_matrix(report):  # a matrix's folder: its fault table, case by case
                    files = write_fault_table(report, matrix_cases("all"))
                    typer.echo(files[0].read_text())
                    typer.echo(f"wrote {report}/: " + ", ".join(p.name for p in files))
                    return
                files = write_report(report)
                _echo_table(report)
                typer.echo(f"wrote {report}/: " + ", ".join(p.name for p in files))
                return
            check_choice("--executor", executor, EXECUTORS)
            if address is not None and executor != "ray":
                raise ConfigError(f"--address {address!r} is for --executor ray")
            n_workers = (os.cpu_count() or 1) if workers is None else workers
            if n_workers < 1:
                raise ConfigError(f"--workers {n_workers}: need at least 1")
            if resume:
                given = [p for p in SETTINGS if _given(ctx, p)]
                if given:
                    names = ", ".join("--" + p.rstrip("_").replace("_", "-") for p in given)
                    raise ConfigError(
                        f"--resume takes the settings from {out}/config.json: leave out {names}"
                    )
                from stepstone.experiments.campaign_runner import read_settings

                settings = read_settings(out)
            else:
                settings = CampaignSettings(
                    terrains=tuple(terrain or DEFAULT_TERRAINS),
                    controllers=tuple(controller or DEFAULT_CONTROLLERS),
                    trials=trials, seed=seed, oracle=oracle, vx_mps=vx, gap_min_m=gap_min,
                    gap_max_m=gap_max, n_stones=stones, margin_m=margin, duration_s=duration,
                    overrides=tuple(set_ or ()), faults=tuple(fault or ()),
                )  # fmt: skip
            if fault_matrix:
                if resume:
                    raise ConfigError("--fault-matrix resumes by itself: run it again as it was")
                if terrain is None:
                    settings = replace(settings, terrains=("random",))
                if controller is None:
                    settings = replace(settings, controllers=("gvmpc",))

            def configure_one(
                name: str, assignments: list[str], vx_mps: float | None, oracle: str
            ) -> tuple[str, Any]:
                return configure(name, None, assignments, vx_mps, None, oracle)

            if fault_matrix:
                _fault_matrix(settings, configure_one, out, severity, dry_run, executor,
                              n_workers, address, interrupted)  # fmt: skip
                return
            spec = build_spec(settings, configure_one)
            if dry_run:
                from stepstone.experiments.campaign_runner import plan_lines

                for line in plan_lines(spec, out, n_workers):
                    typer.echo(line)
                return
            run = _run(spec, out, executor, n_workers, address)
        except StepstoneError as exc:
            fail(exc, EVAL_OPTIONS)
            return
        except KeyboardInterrupt:
            interrupted(f"stopped at once; {out}/trials holds every finished trial")
            return
        from stepstone.experiments.campaign_trial import format_duration

        for note in run.notes:
            typer.echo(f"note: {note}")
        if run.interrupted:
            interrupted(
                f"{run.resumed + run.finished} of {run.total} trials finished, kept in "
                f"{out}/trials; run the same command again (or --resume) to go on"
            )
        _echo_table(out)
        typer.echo(
            f"{run.finished} trials run, {run.resumed} resumed, in {format_duration(run.wall_s)} "
            f"wall; wrote {out}/: " + ", ".join(p.name for p in run.report)
        )
        if run.errors:
            typer.echo(
                f"error: {len(run.errors)} trials raised (listed in {out}/errors.jsonl; "
                "they run again next time)",
                err=True,
            )
            raise typer.Exit(code=1)


def _fault_matrix(
    settings: Any,
    configure: Any,
    out: str,
    severity: str,
    dry_run: bool,
    executor: str,
    workers: int,
    address: str | None,
    interrupted: Callable[[str], None],
) -> None:
    """Run the fault matrix, case by case (module docstring of ``fault_table``)."""
    from stepstone.experiments.campaign_spec import build_spec
    from stepstone.experiments.fault_table import case_folder, matrix_cases, write_fault_table

    cases = matrix_cases(severity)
    specs = []
    for case in cases:  # every case configured before any runs: a bad one fails first
        faults = settings.faults + ((case.spec,) if case.spec else ())
        specs.append(build_spec(replace(settings, faults=faults), configure))
    if dry_run:
        from stepstone.experiments.campaign_runner import plan_lines

        typer.echo(f"fault matrix: {len(cases)} campaigns ({severity} cases and nominal)")
        for case, spec in zip(cases, specs, strict=True):
            lines = plan_lines(spec, str(case_folder(out, case)), workers)
            typer.echo(f"{case.spec or 'nominal'}: {lines[-1] if lines else ''}")
        return
    errors = 0
    for case, spec in zip(cases, specs, strict=True):
        folder = str(case_folder(out, case))
        run = _run(spec, folder, executor, workers, address)
        errors += len(run.errors)
        if run.interrupted:
            write_fault_table(out, cases)
            interrupted(
                f"stopped in {folder}; every finished trial is kept: run the same command "
                "again to go on"
            )
            return
    files = write_fault_table(out, cases)
    typer.echo(Path(files[0]).read_text())
    typer.echo(f"wrote {out}/: " + ", ".join(Path(p).name for p in files))
    if errors:
        typer.echo(f"error: {errors} trials raised (see each case's errors.jsonl)", err=True)
        raise typer.Exit(code=1)


def _given(ctx: Any, name: str) -> bool:
    source = ctx.get_parameter_source(name)
    return source is not None and source.name == "COMMANDLINE"


def _echo_table(out: str) -> None:
    """Print the report's Table I (the first table of table.md)."""
    from pathlib import Path

    text = (Path(out) / "table.md").read_text()
    typer.echo(text.split("\nPer cell:")[0].rstrip())


def _run(spec: Any, out: str, executor: str, workers: int, address: str | None) -> Any:
    """Run the campaign with a progress bar on a terminal, plain lines otherwise."""
    from stepstone.experiments.campaign_runner import CampaignRun, TrialEvent, run_campaign
    from stepstone.experiments.campaign_trial import format_duration

    def start(run: CampaignRun) -> None:
        todo = run.total - run.resumed
        typer.echo(
            f"campaign {out}: {run.total} trials, {run.resumed} already done, {todo} to run "
            f"on {min(workers, max(todo, 1))} {executor} workers (about "
            f"{format_duration(run.estimate_s)}, a rough estimate)"
        )

    if not sys.stdout.isatty():

        def line(e: TrialEvent) -> None:
            if e.resumed:
                return
            r = e.record
            what = (
                f"ERROR {r['error']}"
                if "error" in r
                else f"{r['outcome']}: {r['reason']} ({r['duration_s']:.1f} s sim, "
                f"{r['distance_m']:+.2f} m, {r['wall_s']:.0f} s wall)"
            )
            eta = "" if e.eta_s is None else f", ETA {format_duration(e.eta_s)}"
            typer.echo(
                f"[{e.done}/{e.total}] {r['terrain']} {r['controller']} seed {r['seed']}: "
                f"{what}; successes {e.successes}/{e.done - e.errors}{eta}"
            )

        return run_campaign(spec, out, executor, workers, address, start, line)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               "{task.fields[status]}")  # fmt: skip
    with Progress(*columns) as bar:
        task = bar.add_task("trials", total=len(spec.trials()), status="")

        def show(e: TrialEvent) -> None:
            eta = "" if e.eta_s is None else f", ETA {format_duration(e.eta_s)}"
            status = f"successes {e.successes}/{e.done - e.errors}{eta}"
            bar.update(task, completed=e.done, status=status)

        return run_campaign(spec, out, executor, workers, address, start, show)
