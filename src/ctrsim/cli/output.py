"""What ctrsim run and ctrsim fly share: the exit codes, and a run folder written with its
figure and summary."""

from __future__ import annotations

import sys
from pathlib import Path

from ..terminal import printable

EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_INTERRUPTED = 0, 1, 2, 130


def _summary(result, metrics: dict, out: Path) -> str:
    """The run summary: the scenario, a verdict on each question (ctrsim.results.verdict),
    the folder."""
    from ..results.verdict import verdicts

    lines = [("scenario", printable(result.scenario.name)), *verdicts(result, metrics),
             ("output", str(out))]  # fmt: skip
    return "\n".join(f"{label:<17} {text}" for label, text in lines)


def writable(out: Path) -> bool:
    """Whether the run folder out can be written (made if need be); why not on stderr."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / ".ctrsim-write-test").touch()
        (out / ".ctrsim-write-test").unlink()
    except OSError as exc:
        print(f"ctrsim: cannot write the run folder {out}: {exc.strerror}", file=sys.stderr)
        return False
    return True


def write_run(result, out: Path, animate: bool = False, report: bool = False) -> int:
    """Write result's run folder with its figure (and animation, report), print the
    summary; the exit code (ctrsim run's and ctrsim fly's)."""
    from ..viz.plot import save_figures

    metrics = result.metrics()
    result.save(out, metrics)
    try:
        save_figures(result, out, metrics)
    except Exception as exc:  # the run folder is written; a figure problem is reported
        print(f"ctrsim: could not draw the figure: {exc!r}", file=sys.stderr)
        return EXIT_FAILED
    print(_summary(result, metrics, out))
    if animate:
        from ..viz.animate import animate as write_animation

        write_animation(result, out / "animation.gif")
        print(f"animation         {out / 'animation.gif'}")
    if report:
        from ..viz.report import write_report

        print(f"report            {write_report(out)}")
    if not result.completed:
        errors = result.events_of("error")
        if any(e.detail.get("interrupted") for e in errors):  # Ctrl-C: the folder holds
            print(f"interrupted at t = {errors[0].time:g}; the steps so far are in {out}",
                  file=sys.stderr)  # fmt: skip
            return EXIT_INTERRUPTED
        for e in errors:
            print(f"error at t = {e.time:g}: {e.detail['message']}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
