"""The ``stepstone`` command: run a trial, draw a terrain, open the viewer."""

import os
import sys
from pathlib import Path
from typing import Annotated

import typer

from stepstone.errors import ConfigError, StepstoneError

app = typer.Typer(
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


def _fail(exc: StepstoneError) -> None:
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(code=2)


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
) -> tuple[str, object]:
    """(name, configuration): the registry defaults, the ``--config`` file, the velocity
    shorthands (``--vx`` = ``--set command.vx_mps=``, ``--yaw-rate``), then ``--set``."""
    from stepstone.experiments.single_run import configure_controller
    from stepstone.overrides import apply_overrides, parse_assignments

    name, config = configure_controller(controller, config_file)
    shorthand = {"command.vx_mps": vx, "command.yaw_rate_radps": yaw_rate}
    overrides: dict[str, object] = {k: v for k, v in shorthand.items() if v is not None}
    if overrides and not hasattr(config, "command"):
        raise ConfigError(f"--vx and --yaw-rate set a trot's velocity command: {name!r} has none")
    overrides.update(parse_assignments(assignments or []))
    return name, apply_overrides(config, overrides)


@app.command()
def run(
    terrain: Kind = "random",
    seed: Seed = 0,
    controller: Controller = None,
    duration: Annotated[float, typer.Option(help="time limit, simulated seconds")] = 5.0,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("runs/latest"),
    video: Annotated[bool, typer.Option(help="render a video if OpenGL is available")] = True,
    gap_min: Annotated[float, typer.Option(help="smallest gap, m")] = 0.07,
    gap_max: Annotated[float, typer.Option(help="largest gap, m")] = 0.18,
    oracle: Annotated[bool, typer.Option(help="give the controller ground-truth state")] = False,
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
    """Run one trial and write config.json, log.npz, summary.json, plots and a video."""
    from stepstone.experiments.single_run import RunSpec, run_to_folder
    from stepstone.sim.loop import RunConfig
    from stepstone.sim.world import WorldConfig
    from stepstone.terrain import TerrainConfig

    if list_controllers:
        from stepstone.stack.registry import controllers_table

        typer.echo(controllers_table())
        return
    try:
        name, controller_config = _configure(controller, config, set_, vx, yaw_rate)
        if show_config:
            from stepstone.stack.registry import config_text

            typer.echo(config_text(name, controller_config), nl=False)
            return
        spec = RunSpec(
            terrain=TerrainConfig(kind=terrain, seed=seed, gap_min_m=gap_min, gap_max_m=gap_max),
            controller=name,
            controller_config=controller_config,
            world=WorldConfig(oracle=oracle),
            run=RunConfig(duration_s=duration),
            video=video,
        )
        report = run_to_folder(spec, out)
    except StepstoneError as exc:
        _fail(exc)
        return
    o = report.outcome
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
    out: Annotated[Path, typer.Option(help="PNG path")] = Path("terrain.png"),
    margin: Annotated[float, typer.Option(help="edge margin to outline, m")] = 0.05,
    gap_min: Annotated[float, typer.Option(help="smallest gap, m")] = 0.07,
    gap_max: Annotated[float, typer.Option(help="largest gap, m")] = 0.18,
) -> None:
    """Draw a course top-down with its steppable faces (and their edge margin)."""
    from stepstone.terrain import TerrainConfig, make_terrain, plot_terrain

    try:
        t = make_terrain(TerrainConfig(kind=kind, seed=seed, gap_min_m=gap_min, gap_max_m=gap_max))
        out.parent.mkdir(parents=True, exist_ok=True)
        plot_terrain(t, out, margin_m=margin)
    except StepstoneError as exc:
        _fail(exc)
        return
    typer.echo(f"wrote {out} ({len(t.boxes)} faces, goal at x = {t.goal_x:.2f} m)")


@app.command()
def perceive(
    terrain: Kind = "staggered",
    seed: Seed = 0,
    duration: Annotated[float, typer.Option(help="seconds of standing and looking")] = 1.0,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("runs/perceive"),
    pose_oracle: Annotated[
        bool, typer.Option(help="map with the true pose, not the InEKF's")
    ] = False,
) -> None:
    """Stand on the start platform, map the stones ahead: depth.png, map.png, perception.json."""
    from stepstone.experiments.perception_run import PerceptionRunSpec, run_perception
    from stepstone.terrain import TerrainConfig

    try:
        spec = PerceptionRunSpec(
            TerrainConfig(kind=terrain, seed=seed), duration_s=duration, pose_oracle=pose_oracle
        )
        figures = run_perception(spec, out)
    except StepstoneError as exc:
        _fail(exc)
        return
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
        name, controller_config = _configure(controller, config, set_)
        entry = controller_entry(name)
        world = World(
            make_terrain(TerrainConfig(kind=terrain, seed=seed)),
            WorldConfig(oracle=entry.needs_oracle),
        )
        ctrl = entry.make(controller_config)
    except StepstoneError as exc:
        _fail(exc)
        return
    with mujoco.viewer.launch_passive(world.model, world.data) as viewer:
        result = run_trial(
            world,
            ctrl,
            RunConfig(duration_s=duration, record=False),
            on_step=lambda w: viewer.sync(),
        )
    typer.echo(f"{result.outcome.kind.value}: {result.outcome.reason}")


if __name__ == "__main__":
    app()
