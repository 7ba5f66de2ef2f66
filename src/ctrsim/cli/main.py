"""Command line: a thin shell over the Python API."""

from __future__ import annotations

import argparse
import inspect
import os
import shutil
import sys
import textwrap
import time
import warnings
from pathlib import Path

from .. import __version__
from ..errors import CtrsimError, ScenarioError, ScenarioWarning
from ..scenario import builtin_names, load_scenario, with_overrides
from ..sweep.spec import SweepError
from ..terminal import (
    RunProgress,
    folder_name,
    parse_set,
    positive_int,
    print_problems,
    printable,
    show_warning,
)
from ..viz.series import KINDS
from .export import add_export_command
from .fly import add_fly_commands
from .output import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_OK, writable, write_run
from .validate import cmd_validate


def cmd_run(args: argparse.Namespace) -> int:
    """ctrsim run: simulate, write the run folder and the figure, print a summary."""
    from ..engine.simulate import simulate

    scenario = load_scenario(args.scenario, outside_files=args.outside_files)
    if args.set:
        scenario = with_overrides(scenario, parse_set(args.set))
    out = Path(args.out) if args.out else Path("runs") / folder_name(scenario.name)
    if not writable(out):  # fail before simulating, not after
        return EXIT_FAILED
    progress = RunProgress("run ")
    result = simulate(scenario, progress=progress)
    progress.close()
    return write_run(result, out, args.animate, args.report)


def _load_run(run_dir: str):
    """A run folder as a Result, or a clear error."""
    from ..results.result import Result

    return Result.load(run_dir)


def cmd_animate(args: argparse.Namespace) -> int:
    """ctrsim animate: write an animation of a run folder."""
    from ..viz.animate import animate

    result = _load_run(args.run_dir)
    out = Path(args.out) if args.out else Path(args.run_dir) / "animation.gif"
    animate(result, out, fps=args.fps, speed=args.speed, agent=args.agent,
            until_formed=args.until_formed)  # fmt: skip
    print(f"animation written to {out}")
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    """ctrsim plot: write one time-series figure, or an agent's map, of a run folder."""
    from ..viz.animate import save_map
    from ..viz.series import save_series

    result = _load_run(args.run_dir)
    out = Path(args.out) if args.out else Path(args.run_dir) / f"{args.kind}.png"
    if args.kind != "map" and (args.agent is not None or args.time is not None):
        raise ValueError(f"--agent and --time are for --kind map, not --kind {args.kind}")
    if args.kind == "map":
        save_map(
            result, args.agent or 0, float(result.t[-1]) if args.time is None else args.time, out
        )
    else:
        out = save_series(result, args.kind, out)
    print(f"{args.kind} plot written to {out}")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    """ctrsim report: write the self-contained HTML report of a run folder."""
    from ..viz.report import write_report

    _load_run(args.run_dir)  # a clear error for a folder that is not a run
    print(f"report written to {write_report(args.run_dir, args.out)}")
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    """ctrsim sweep: run (or resume) a sweep into DIR/results.sqlite."""
    from ..sweep import format_table, load_sweep, read_rows, run_sweep, summarise

    sweep = load_sweep(args.sweep)
    ran, skipped = run_sweep(sweep, args.out, workers=args.workers, dask=args.dask,
                             keep_trajectories=args.keep_trajectories)  # fmt: skip
    grid, rows = read_rows(args.out)
    print(f"{sweep.name}: {ran} runs now, {skipped} already done, {len(rows)} of {sweep.total}")
    print(format_table(summarise(grid, rows, sweep.keys)), end="")
    failed = sum(r["status"] != "ok" for r in rows)
    if failed:
        print(f"{failed} run(s) failed: their error text is in {args.out}/results.sqlite")
    return EXIT_FAILED if rows and failed == len(rows) else EXIT_OK


def cmd_sweep_report(args: argparse.Namespace) -> int:
    """ctrsim sweep-report: plots and a markdown table of a sweep folder."""
    from ..viz.sweep_report import write_sweep_report

    print(f"report written to {write_sweep_report(args.dir, csv_out=args.csv)}")
    return EXIT_OK


def cmd_list(args: argparse.Namespace) -> int:
    """ctrsim list: the built-in scenarios and sweeps with their descriptions, wrapped to
    the terminal."""
    from ..sweep.spec import builtin_sweeps, load_sweep

    width = max(60, shutil.get_terminal_size((100, 24)).columns - 1)
    warnings.simplefilter("ignore", ScenarioWarning)  # listing is not running (main resets)
    entries = [(name, load_scenario(name).description) for name in builtin_names()]
    entries += [(f"{name} (sweep)", load_sweep(name).description) for name in builtin_sweeps()]
    column = max(len(name) for name, _ in entries)
    for name, text in entries:
        head = f"{name:{column}s}  "
        print(
            textwrap.fill(
                text,
                width,
                initial_indent=head,
                subsequent_indent=" " * len(head),
                break_on_hyphens=False,
            )
        )
    return EXIT_OK


def cmd_warmup(args: argparse.Namespace) -> int:
    """ctrsim warmup: compile every numba kernel into numba's cache ahead of a first run."""
    from ..engine.warmup import compile_all

    began = time.perf_counter()
    compile_all()
    print(f"kernels compiled or loaded from numba's cache in {time.perf_counter() - began:.1f} s")
    return EXIT_OK


def _command(sub, func, name: str, **texts: str) -> argparse.ArgumentParser:
    """A subcommand parser that runs func."""
    parser = sub.add_parser(name, **texts)
    parser.set_defaults(func=func)
    return parser


def _run_dir(parser: argparse.ArgumentParser) -> None:
    """The RUN_DIR argument of the commands that read a run folder."""
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by ctrsim run")


def _add_run(sub) -> None:
    """ctrsim run SCENARIO: simulate and write a run folder."""
    run = _command(
        sub, cmd_run,
        "run", help="simulate a scenario and write its run folder",
        description="Simulate SCENARIO and write scenario.toml, trajectory.npz, events.jsonl, "
        "metrics.json and trajectory.png into DIR. Exit 0 when the run completed (formation "
        "reached or not), 2 for an invalid scenario, 130 on Ctrl-C (DIR holds the steps "
        "computed so far), 1 otherwise.",
    )  # fmt: skip
    run.add_argument("scenario", metavar="SCENARIO", help="built-in name or path to a .toml file")
    run.add_argument("--out", metavar="DIR", help="output folder (default: runs/<name>)")
    run.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                     help="override a scenario key, e.g. --set sim.memory=static "
                     "(repeatable; VALUE is read as TOML)")  # fmt: skip
    run.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.gif into DIR (see ctrsim animate)",
    )
    run.add_argument("--report", action="store_true",
                     help="also write report.html into DIR (see ctrsim report)")  # fmt: skip
    _outside_files(run)


def _outside_files(parser: argparse.ArgumentParser) -> None:
    """--outside-files: let a scenario name files outside its own folder."""
    parser.add_argument("--outside-files", action="store_true",
                        help="let the scenario name files (an obstacle's geojson) outside its "
                        "own folder: an absolute path, .. or a link out of it")  # fmt: skip


def _add_run_folder_commands(sub) -> None:
    """ctrsim animate, plot and report: the commands that read a run folder."""
    anim = _command(
        sub, cmd_animate,
        "animate", help="animate a run folder (GIF, or MP4 with the video extra)",
        description="Render a run folder as an animation: obstacles, margins, each agent with "
        "its heading, sensing disk, fading trail, current waypoints, rank and phase. GIF by "
        'default; an .mp4 --out needs pip install "ctrsim[video]".',
    )  # fmt: skip
    _run_dir(anim)
    anim.add_argument(
        "--out", metavar="FILE", help="output .gif or .mp4 (default RUN_DIR/animation.gif)"
    )
    from ..viz import animate as animation  # numba-free: the API's defaults are the CLI's

    fps = inspect.signature(animation.animate).parameters["fps"].default
    anim.add_argument("--fps", type=float, default=fps, help="frames per second (default "
                      "%(default)g)")  # fmt: skip
    anim.add_argument(
        "--agent",
        type=int,
        metavar="I",
        help="draw agent I's own map in every frame (recomputed by replaying the run)",
    )
    anim.add_argument("--until-formed", action="store_true",
                      help="end once the formation has held (t_f + hold time)")  # fmt: skip
    anim.add_argument(
        "--speed",
        type=float,
        metavar="X",
        help="simulated seconds per second of animation (default: the run in "
        f"{animation.DEFAULT_SECONDS:g} s)",
    )
    plot = _command(
        sub, cmd_plot,
        "plot", help="time-series plots of a run folder",
        description="Plot a run's time series as PNG: errors (each agent's radius error and "
        "the side errors), distances (pairwise, against l_a - eps_a) or phases (phase and "
        "rank timeline with the replans).",
    )  # fmt: skip
    _run_dir(plot)
    plot.add_argument("--kind", choices=(*KINDS, "map"), required=True,
                      help="which time series, or map: an agent's own map")  # fmt: skip
    plot.add_argument("--agent", type=int, metavar="I", help="--kind map: whose (default 0)")
    plot.add_argument(
        "--time",
        type=float,
        metavar="T",
        help="--kind map: at the recorded time nearest T s (default the end)",
    )
    plot.add_argument("--out", metavar="FILE", help="output PNG (default RUN_DIR/KIND.png)")
    rep = _command(
        sub, cmd_report,
        "report", help="write a self-contained HTML report of a run folder",
        description="Write one HTML file that opens offline: a replay of the run (play, "
        "pause, time slider, speed, layers for sensing disks, plans and trails), its time "
        "series, metrics and scenario.",
    )  # fmt: skip
    _run_dir(rep)
    rep.add_argument("--out", metavar="FILE", help="output file (default RUN_DIR/report.html)")


def _add_sweep_commands(sub) -> None:
    """ctrsim sweep and sweep-report."""
    swp = _command(
        sub, cmd_sweep,
        "sweep", help="run a Monte Carlo sweep (resumable)",
        description="Run every run of SWEEP (a sweep .toml or a built-in sweep name) into "
        "DIR/results.sqlite, one row per run committed as it finishes. Running the same "
        "command again resumes: finished runs are skipped. A local process pool by default; "
        '--dask local or --dask tcp://host:8786 needs pip install "ctrsim[dask]".',
    )  # fmt: skip
    swp.add_argument("sweep", metavar="SWEEP", help="a sweep .toml file or a built-in sweep")
    swp.add_argument("--out", metavar="DIR", required=True, help="the sweep folder")
    swp.add_argument("--workers", type=positive_int, metavar="N",
                     help="worker processes (default: the CPU count)")  # fmt: skip
    swp.add_argument(
        "--dask",
        metavar="local|ADDRESS",
        help="run on a dask LocalCluster ('local') or an existing scheduler",
    )
    swp.add_argument("--keep-trajectories", action="store_true",
                     help="also write each run's folder under DIR/runs/")  # fmt: skip
    srep = _command(
        sub, cmd_sweep_report,
        "sweep-report", help="plots and tables of a sweep folder",
        description="Success rate, deadlock rate and time to formation against each grid "
        "dimension: DIR/report.md with one PNG per dimension; --csv adds DIR/runs.csv.",
    )  # fmt: skip
    srep.add_argument("dir", metavar="DIR", help="a folder written by ctrsim sweep")
    srep.add_argument("--csv", action="store_true", help="also export every run to runs.csv")


def _add_scenario_commands(sub) -> None:
    """ctrsim validate and list: scenario files and the built-in ones."""
    val = _command(
        sub, cmd_validate,
        "validate", help="check a scenario file",
        description="Load and validate a scenario, or a sweep file (every point's scenario); "
        "list every problem. Exit 0 if valid, 2 if not.",
    )  # fmt: skip
    val.add_argument("file", metavar="FILE", help="built-in name or path to a .toml file")
    _outside_files(val)
    _command(
        sub, cmd_warmup,
        "warmup", help="compile the numba kernels ahead of time (for images and cluster nodes)",
        description="Compile every numba kernel a run uses into numba's cache, so that the "
        "first run does not spend tens of seconds compiling them.",
    )  # fmt: skip
    _command(
        sub,
        cmd_list,
        "list",
        help="list the built-in scenarios",
        description="List the built-in scenarios with their descriptions.",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ctrsim command."""
    parser = argparse.ArgumentParser(
        prog="ctrsim",
        description="Decentralized multi-UAV close target reconnaissance: plan with A* on "
        "sensed grid maps, then circle the target in a regular polygon.",
        epilog=f"Exit status: {EXIT_OK} done, {EXIT_INVALID} an invalid scenario or sweep "
        f"file, {EXIT_INTERRUPTED} interrupted (Ctrl-C; what finished is stored), "
        f"{EXIT_FAILED} any other failure.",
    )
    parser.add_argument("--version", action="version", version=f"ctrsim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # one helper per group of commands, in the order that --help lists them
    for add in (_add_run, _add_run_folder_commands, _add_sweep_commands, _add_scenario_commands):
        add(sub)
    add_export_command(sub, _command, _run_dir)
    add_fly_commands(sub, _command)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ctrsim console script."""
    args = build_parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = show_warning
            return args.func(args)
    except ScenarioError as exc:
        print_problems(exc)
        return EXIT_INVALID
    except BrokenPipeError:  # `ctrsim list | head`: the reader has gone; end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (OSError, CtrsimError, ValueError) as exc:
        lines = str(exc).splitlines() or [""]  # one escaped line each, kept as lines
        print("ctrsim: " + "\n".join(printable(line) for line in lines), file=sys.stderr)
        return EXIT_INVALID if isinstance(exc, SweepError) else EXIT_FAILED
    except KeyboardInterrupt:
        print(f"ctrsim: interrupted; {INTERRUPTED.get(args.command, 'nothing was written')}",
              file=sys.stderr)  # fmt: skip
        return EXIT_INTERRUPTED


# what a command interrupted by Ctrl-C outside a run (its steps, kept) has left
INTERRUPTED = {
    "sweep": "the finished runs are stored, and the sweep resumes when run again",
    "run": "the run folder is as it was before, or written whole",
    "fly": "the run folder is as it was before, or written whole",
}


if __name__ == "__main__":
    sys.exit(main())
