"""The ``stepstone`` command: run a trial, draw a terrain, open the viewer.

Every error a user can cause is one line ``error: …`` on stderr and exit status 2: a
bad option value (``--seed 1.5``: the framework's own usage errors, reformatted by
:class:`_Group`), a configuration out of range (the message names the option, e.g.
``--duration``, not the Python field ``duration_s``: :func:`_fail`), a file-system
problem (the path and what is wrong).  An interrupted run (Ctrl-C, SIGTERM) writes what
is complete, says so in one line and exits 130.
"""

import os
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from stepstone.errors import ConfigError, OutputError, StepstoneError, check_choice, check_real

EXIT_INTERRUPTED = 130


class _Group(TyperGroup):
    """The root command: the framework's usage errors (a bad value, an unknown option)
    become ``error: …`` and exit 2 instead of a framed box."""

    def main(  # the same parameters as TyperGroup.main, passed on by name
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> Any:
        kwargs = {"args": args, "prog_name": prog_name, "complete_var": complete_var, **extra}
        kwargs["windows_expand_args"] = windows_expand_args
        if not standalone_mode:
            return super().main(standalone_mode=False, **kwargs)
        try:
            rv = super().main(standalone_mode=False, **kwargs)
        except typer.Abort as exc:  # end of input (EOFError), or an explicit abort
            cause = exc.__cause__
            typer.echo(f"error: {cause or 'aborted'} ({type(cause).__name__})", err=True)
            sys.exit(2)
        except typer.TyperException as exc:  # the framework's usage errors
            if type(exc).__name__ == "NoArgsIsHelpError":  # bare `stepstone`: the help
                exc.show()  # type: ignore[attr-defined]
                sys.exit(getattr(exc, "exit_code", 2))
            message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
            typer.echo(f"error: {message}{_given(exc, args)}{_help_hint(exc)}", err=True)
            sys.exit(2)
        sys.exit(rv if isinstance(rv, int) else 0)


def _given(exc: Exception, args: Sequence[str] | None) -> str:
    """`` (got '1.5')``: the value the user gave the option a usage error is about."""
    opts = getattr(getattr(exc, "param", None), "opts", None) or []
    argv = list(sys.argv[1:] if args is None else args)
    for i, token in enumerate(argv):
        for opt in opts:
            if token == opt and i + 1 < len(argv):
                return f" (got {argv[i + 1]!r})"
            if token.startswith(f"{opt}="):
                return f" (got {token[len(opt) + 1 :]!r})"
    return ""


def _help_hint(exc: Exception) -> str:
    """`` (see stepstone run --help)`` for a usage error of ``stepstone run``."""
    ctx = getattr(exc, "ctx", None)
    if ctx is None:
        return ""
    sub = ctx.command_path.split(" ", 1)[1:]  # without the program name
    return f" (see {' '.join(['stepstone', *sub])} --help)"


app = typer.Typer(
    cls=_Group,
    help="stepstone: a Unitree A1 trotting over stepping stones in MuJoCo.",
    no_args_is_help=True,
    add_completion=False,
)

Kind = Annotated[
    str, typer.Option("--terrain", "-t", help="aligned | staggered | random | flat (| slope)")
]
KindOnly = Annotated[
    str, typer.Option("--kind", "-k", help="aligned | staggered | random | flat (| slope)")
]


def _add_library_commands() -> None:
    from stepstone.cli_library import library_app

    app.add_typer(library_app, name="library")


_add_library_commands()

Seed = Annotated[int, typer.Option("--seed", "-s", help="terrain seed (same seed, same course)")]


#: Python field (or dotted path) -> the option that sets it, per command: messages name
#: what the user typed.
RUN_OPTIONS = {
    "duration_s": "--duration",
    "gap_min_m": "--gap-min",
    "gap_max_m": "--gap-max",
    "seed": "--seed",
    "out_dir": "--out",
    "command.vx_mps": "--vx",
    "command.yaw_rate_radps": "--yaw-rate",
    "overwrite=True": "--overwrite",
}
TERRAIN_OPTIONS = {
    "seed": "--seed",
    "gap_min_m": "--gap-min",
    "gap_max_m": "--gap-max",
    "margin_m": "--margin",
}
PERCEIVE_OPTIONS = {
    "seed": "--seed",
    "duration_s": "--duration",
    "out_dir": "--out",
    "overwrite=True": "--overwrite",
}


def option_message(message: str, options: Mapping[str, str]) -> str:
    """``message`` with each Python field of ``options`` replaced by its CLI option:
    ``duration_s=0.0 is out of range`` -> ``--duration 0.0 is out of range``."""
    for field, option in options.items():
        if "=" in field:  # a whole phrase
            message = message.replace(field, option)
            continue
        pattern = re.escape(field)
        message = re.sub(rf"(?<![\w.\[]){pattern}=", f"{option} ", message)
        if "_" in field or "." in field:  # a distinctive name: also where it stands alone
            message = re.sub(rf"(?<![\w.\[-]){pattern}(?![\w\[])", option, message)
    return message


def _fail(exc: StepstoneError, options: Mapping[str, str] | None = None) -> None:
    typer.echo(f"error: {option_message(str(exc), options or {})}", err=True)
    raise typer.Exit(code=2)


def _interrupted(what: str) -> None:
    typer.echo(f"interrupted: {what}", err=True)
    raise typer.Exit(code=EXIT_INTERRUPTED)


def _check_kind(option: str, kind: str) -> None:
    from stepstone.terrain.config import ALL_TERRAIN_KINDS

    if kind not in ALL_TERRAIN_KINDS:
        raise ConfigError(
            f"{option} {kind!r} is not a terrain kind: choose one of {', '.join(ALL_TERRAIN_KINDS)}"
        )


OutFolder = Annotated[
    str,
    typer.Option(
        "--out", help="output folder (created; refused if it holds files, see --overwrite)"
    ),
]
Overwrite = Annotated[
    bool,
    typer.Option(
        "--overwrite",
        help="reuse a folder holding an earlier run: its files are deleted first (files "
        "stepstone did not write are never touched: such a folder is refused)",
    ),
]

Controller = Annotated[
    str | None,
    typer.Option(
        help="controller name: stand | gvmpc | convex | gvmpc-library | convex-library "
        "(see --list-controllers; default stand, or the --config file's)"
    ),
]
SetField = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="override a field of the controller's configuration, KEY=VALUE by dotted "
        "path (repeatable): --set mpc_config.horizon=12 --set swing.kp=1200,1200,1500",
    ),
]
ConfigFile = Annotated[
    Path | None,
    typer.Option(
        "--config",
        help="JSON or TOML file of controller fields (as --show-config prints them), or a "
        "run's config.json; --vx, --yaw-rate and --set apply on top",
    ),
]


def _configure(
    controller: str | None,
    config_file: Path | None,
    assignments: list[str] | None,
    vx: float | None = None,
    yaw_rate: float | None = None,
    oracle: str = "none",
) -> tuple[str, object]:
    """(name, configuration): the registry defaults, the ``--config`` file, the velocity
    shorthands (``--vx`` = ``--set command.vx_mps=``, ``--yaw-rate``; a stone trot's
    command is ``trot.command``), ``--oracle`` (a stone trot's ``state_source`` and
    ``map_source``), then ``--set``."""
    from stepstone.experiments.single_run import configure_controller
    from stepstone.overrides import apply_overrides, parse_assignments
    from stepstone.stack.registry import controller_entry

    check_choice("--oracle", oracle, ORACLES)
    name, config = configure_controller(controller, config_file)
    entry = controller_entry(name)
    path = entry.command_path(config)
    shorthand = {f"{path}.vx_mps": vx, f"{path}.yaw_rate_radps": yaw_rate}
    overrides: dict[str, object] = {k: v for k, v in shorthand.items() if v is not None}
    if overrides and not path:
        raise ConfigError(f"--vx and --yaw-rate set a trot's velocity command: {name!r} has none")
    if entry.takes_course:
        overrides["state_source"] = "oracle" if oracle in ("state", "both") else "estimator"
        overrides["map_source"] = "oracle" if oracle in ("map", "both") else "camera"
    overrides.update(parse_assignments(assignments or []))
    config = apply_overrides(config, overrides)
    entry.check_command(config)  # the commands it is measured to handle
    return name, config


ORACLES = ("none", "state", "map", "both")


@app.command()
def run(
    terrain: Kind = "random",
    seed: Seed = 0,
    controller: Controller = None,
    duration: Annotated[float, typer.Option(help="time limit, simulated seconds")] = 5.0,
    out: OutFolder = "runs/latest",
    overwrite: Overwrite = False,
    video: Annotated[bool, typer.Option(help="render a video if OpenGL is available")] = True,
    gap_min: Annotated[float, typer.Option(help="smallest gap, m")] = 0.07,
    gap_max: Annotated[float, typer.Option(help="largest gap, m")] = 0.18,
    oracle: Annotated[
        str,
        typer.Option(
            help="none | state | map | both: ground truth instead of the stone trots' "
            "estimator (state) and camera map (map); the other trots always read the state"
        ),
    ] = "none",
    vx: Annotated[
        float | None,
        typer.Option(help="trot: forward speed command, m/s (= --set command.vx_mps=; 0.25)"),
    ] = None,
    yaw_rate: Annotated[
        float | None,
        typer.Option(help="trot: yaw-rate command, rad/s (= --set command.yaw_rate_radps=; 0)"),
    ] = None,
    set_: SetField = None,
    config: ConfigFile = None,
    list_controllers: Annotated[
        bool, typer.Option("--list-controllers", help="list the controllers and exit")
    ] = False,
    show_config: Annotated[
        bool,
        typer.Option(
            "--show-config", help="print the controller's configuration (overrides applied), exit"
        ),
    ] = False,
) -> None:
    """Run one trial and write config.json, log.npz, summary.json, plots and a video.

    Ctrl-C (or SIGTERM) stops the trial: what ran is written, summary.json says
    "interrupted": true, and the exit status is 130 (a second Ctrl-C stops at once).
    """
    from stepstone.experiments.single_run import RunSpec, run_to_folder
    from stepstone.sim.loop import RunConfig
    from stepstone.sim.world import WorldConfig
    from stepstone.terrain import TerrainConfig

    if list_controllers:
        from stepstone.stack.registry import controllers_table

        typer.echo(controllers_table())
        return
    try:
        _check_kind("--terrain", terrain)
        name, controller_config = _configure(controller, config, set_, vx, yaw_rate, oracle)
        if show_config:
            from stepstone.stack.registry import config_text

            typer.echo(config_text(name, controller_config), nl=False)
            return
        spec = RunSpec(
            terrain=TerrainConfig(kind=terrain, seed=seed, gap_min_m=gap_min, gap_max_m=gap_max),
            controller=name,
            controller_config=controller_config,
            world=WorldConfig(oracle=oracle != "none"),
            run=RunConfig(duration_s=duration),
            video=video,
        )
        report = run_to_folder(spec, out, overwrite=overwrite)
    except StepstoneError as exc:
        _fail(exc, RUN_OPTIONS)
        return
    except KeyboardInterrupt:
        _interrupted(f"stopped at once; {out}/ holds only complete files")
        return
    o = report.outcome
    if report.interrupted:
        names = ", ".join(p.name for p in report.files)
        _interrupted(f"{o.reason} after {o.duration_s:.2f} s; wrote {report.out_dir}/: {names}")
    typer.echo(
        f"{o.kind.value}: {o.reason} after {o.duration_s:.2f} s, {o.distance_m:+.2f} m, "
        f"{len(o.footsteps)} footsteps ({report.wall_s:.1f} s wall)"
    )
    if report.video_note and video:
        typer.echo(f"no video: {report.video_note}")
    typer.echo(f"wrote {report.out_dir}/: " + ", ".join(p.name for p in report.files))


@app.command("terrain")
def terrain_picture(
    kind: KindOnly = "random",
    seed: Seed = 0,
    out: Annotated[
        str,
        typer.Option(help="picture file (.png, .pdf, .svg); a folder: FOLDER/terrain.png"),
    ] = "terrain.png",
    margin: Annotated[float, typer.Option(help="edge margin to outline, m, [0, 0.5]")] = 0.05,
    gap_min: Annotated[float, typer.Option(help="smallest gap, m")] = 0.07,
    gap_max: Annotated[float, typer.Option(help="largest gap, m")] = 0.18,
) -> None:
    """Draw a course top-down with its steppable faces (and their edge margin)."""
    from stepstone.sim.files import os_error, write_atomic
    from stepstone.terrain import TerrainConfig, make_terrain, plot_terrain

    try:
        _check_kind("--kind", kind)
        check_real("margin_m", margin, 0.0, 0.5)
        config = TerrainConfig(kind=kind, seed=seed, gap_min_m=gap_min, gap_max_m=gap_max)
        path = _picture_path(out)
        t = make_terrain(config)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise os_error(path.parent, exc, "create the folder") from exc
        write_atomic(path, lambda tmp: plot_terrain(t, tmp, margin_m=margin))
    except StepstoneError as exc:
        _fail(exc, TERRAIN_OPTIONS)
        return
    typer.echo(f"wrote {path} ({len(t.boxes)} faces, goal at x = {t.goal_x:.2f} m)")


PICTURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def _picture_path(out: str) -> Path:
    """The file ``terrain --out`` writes: ``out`` itself (a picture suffix is required),
    or ``out/terrain.png`` for an existing folder."""
    if not out.strip() or "\0" in out:
        raise OutputError(f"--out {out!r} is not a picture file name, e.g. terrain.png")
    path = Path(out)
    try:
        if path.is_dir():
            return path / "terrain.png"
    except OSError as exc:  # e.g. a name too long
        raise OutputError(f"--out {out!r}: {exc.strerror or exc}") from exc
    if path.suffix.lower() not in PICTURE_SUFFIXES:
        raise OutputError(
            f"--out {out!r}: {path.suffix or 'no suffix'} is not a picture format: "
            f"name a {', '.join(PICTURE_SUFFIXES)} file (or an existing folder)"
        )
    return path


@app.command()
def perceive(
    terrain: Kind = "staggered",
    seed: Seed = 0,
    duration: Annotated[float, typer.Option(help="seconds of standing and looking")] = 1.0,
    out: OutFolder = "runs/perceive",
    overwrite: Overwrite = False,
    pose_oracle: Annotated[
        bool, typer.Option(help="map with the true pose, not the InEKF's")
    ] = False,
) -> None:
    """Stand on the start platform, map the stones ahead: depth.png, map.png, perception.json."""
    from stepstone.experiments.perception_run import PerceptionRunSpec, run_perception
    from stepstone.terrain import TerrainConfig

    try:
        _check_kind("--terrain", terrain)
        spec = PerceptionRunSpec(
            TerrainConfig(kind=terrain, seed=seed), duration_s=duration, pose_oracle=pose_oracle
        )
        figures = run_perception(spec, out, overwrite=overwrite)
    except StepstoneError as exc:
        _fail(exc, PERCEIVE_OPTIONS)
        return
    except KeyboardInterrupt:
        _interrupted(f"stopped at once; {out}/ holds only complete files")
        return
    if figures["interrupted"]:
        _interrupted(f"after {int(figures['frames'])} depth frames; wrote {out}/ (the map so far)")
    typer.echo(
        f"{int(figures['frames'])} depth frames, {int(figures['known_cells'])} mapped cells, "
        f"steppable-mask IoU vs ground truth {figures['mask_iou_vs_truth']:.3f}"
    )
    typer.echo(f"wrote {out}/: depth.png, map.png, perception.json")


@app.command()
def view(
    terrain: Kind = "random",
    seed: Seed = 0,
    controller: Controller = None,
    duration: Annotated[float, typer.Option(help="simulated seconds")] = 30.0,
    set_: SetField = None,
    config: ConfigFile = None,
) -> None:
    """Watch a trial in MuJoCo's interactive viewer (needs a display)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        typer.echo("error: no display (DISPLAY is unset); use `stepstone run --video`", err=True)
        raise typer.Exit(code=1)
    import mujoco.viewer

    from stepstone.sim.loop import RunConfig, run_trial
    from stepstone.sim.world import World, WorldConfig
    from stepstone.stack.registry import controller_entry
    from stepstone.terrain import TerrainConfig, make_terrain

    try:
        _check_kind("--terrain", terrain)
        run_config = RunConfig(duration_s=duration, record=False)
        name, controller_config = _configure(controller, config, set_)
        entry = controller_entry(name)
        world = World(
            make_terrain(TerrainConfig(kind=terrain, seed=seed)),
            WorldConfig(oracle=entry.needs_oracle),
        )
        ctrl = entry.make(controller_config)
    except StepstoneError as exc:
        _fail(exc, RUN_OPTIONS)
        return
    with mujoco.viewer.launch_passive(world.model, world.data) as viewer:
        result = run_trial(
            world,
            ctrl,
            run_config,
            on_step=lambda w: viewer.sync(),
        )
    typer.echo(f"{result.outcome.kind.value}: {result.outcome.reason}")


if __name__ == "__main__":
    app()
