"""Regenerate the README's pictures in docs/ from the built-in scenarios and
docs/on-the-map (which needs the geo extra), and with --sweeps the sweep reports, so
every picture is what the current code draws.

Run on demand: python docs/make_pictures.py [--sweeps] [--workers N]. The report's
screenshot needs the browser extra and /usr/bin/chromium; without them it is skipped
and said so.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

import ctrsim
from ctrsim.scenario import with_overrides
from ctrsim.sweep import load_sweep, run_sweep
from ctrsim.viz.animate import animate, save_map
from ctrsim.viz.plot import save_figures
from ctrsim.viz.report import write_report

DOCS = Path(__file__).resolve().parent
RUNS = {  # picture name: (built-in or scenario file, overrides)
    "paper-fig1": ("paper-fig1", {}),
    "paper-fig2": ("paper-fig2", {}),
    "pocket-none": ("pocket", {}),
    "pocket-static": ("pocket", {"sim.memory": "static"}),
    "ring-6": ("ring-6", {}),
    "paper-fig3": ("paper-fig3", {}),
    "convoy": ("convoy", {}),
    "on-the-map": (str(DOCS / "on-the-map" / "on-the-map.toml"), {}),
}


def _screenshot(page: Path, out: Path) -> None:
    """The report page at t = 60 s (frame 120 of paper-fig1's 1,601) as a PNG, 1280 px
    wide: the verdicts, the replay with agent 0's own map, its panel."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=["--no-sandbox"])
        view = browser.new_page(viewport={"width": 1280, "height": 1000})
        view.goto(page.as_uri())
        view.wait_for_selector("#agents tbody tr")
        view.fill("#slider", "120")
        view.screenshot(path=str(out))
        browser.close()


def pictures(tmp: Path) -> None:
    """Every run's figure, paper-fig1's animation, an agent's map and the report page."""
    for name, (builtin, overrides) in RUNS.items():
        result = ctrsim.simulate(with_overrides(ctrsim.load_scenario(builtin), overrides))
        folder = result.save(tmp / name)
        save_figures(result, folder)
        if name == "paper-fig3":
            shutil.copy(folder / "trajectory-3d.png", DOCS / "paper-fig3-3d.png")
            shutil.copy(folder / "trajectory.png", DOCS / "paper-fig3-top.png")
            continue
        shutil.copy(folder / "trajectory.png", DOCS / f"{name}.png")
        if name == "paper-fig1":
            animate(result, DOCS / "paper-fig1.gif", progress=None)
            save_map(result, 0, 60.0, DOCS / "paper-fig1-map.png")
            page = write_report(folder)
            try:
                _screenshot(page, DOCS / "report.png")
            except Exception as exc:  # no playwright or chromium: keep the old picture
                print(f"report screenshot skipped: {exc!r}")
        print(f"{name}: done")


def sweeps(tmp: Path, workers: int) -> None:
    """The deadlock-study and law-study reports, their tables and PNGs, into docs/."""
    from ctrsim.viz.sweep_report import write_sweep_report

    studies = ("deadlock-study", "law-study", "robustness-study", "wind-study",
               "target-speed-study", "comms-study")  # fmt: skip
    for name in studies:
        out = tmp / name
        run_sweep(load_sweep(name), out, workers=workers, progress=None)
        write_sweep_report(out)
        target = DOCS / name
        target.mkdir(exist_ok=True)
        for f in [out / "report.md", *out.glob("by-*.png")]:
            shutil.copy(f, target / f.name)
        if name in LINES:
            lines_figure(out, *LINES[name]).savefig(target / "lines.png", dpi=110)
        if name == "comms-study":
            comms_figure(out).savefig(target / "lines.png", dpi=110)
        print(f"{name}: done")


LINES = {  # a study's line figure: the x axis, the keys of one line, the panel key
    "wind-study": ("wind.velocity", ("formation.spacing", "vehicle"), "vehicle"),
    "target-speed-study": ("target.path", ("formation.spacing", "vehicle"), "agents.starts"),
}


def _label(key: str, value: object) -> str:
    """A grid value (as the sweep's rows hold it: JSON for a table or a list) as a study
    figure names it."""
    if isinstance(value, str) and value[:1] in "[{":
        value = json.loads(value)
    if key == "vehicle":
        name = value["model"] + (f" {value['min_turn_radius']:g} m" if "min_turn_radius" in value
                                 else "")  # fmt: skip
        return name + (" band" if "airspeed_range" in value else "")
    if key == "wind.velocity":
        return f"{value[0]:g}"
    if key == "target.path":  # the road's first 90 m over the first point's time
        return "0" if len(value) == 1 else f"{90.0 / value[0][0]:g}"
    if key == "agents.starts":
        return f"n = {len(value)}"
    return str(value)


def lines_figure(folder: Path, x_key: str, line_keys: tuple[str, ...], panel_key: str):
    """For a study: one column per value of panel_key, against x_key with one line per
    combination of line_keys: the share of runs formed, the median final slot error
    (time spacing) or side error (angle spacing), and the median formation_held_fraction."""
    import numpy as np
    from matplotlib.figure import Figure

    from ctrsim.sweep.store import read_rows

    _, rows = read_rows(folder)
    rows = [r for r in rows if r["status"] == "ok"]
    panels = sorted({_label(panel_key, r[panel_key]) for r in rows}, key=lambda v: (len(v), v))
    xs = sorted({_label(x_key, r[x_key]) for r in rows}, key=float)
    fig = Figure(figsize=(3.2 * len(panels), 7.8), layout="constrained")
    axes = fig.subplots(3, len(panels), sharex=True, sharey="row", squeeze=False)
    for col, panel in enumerate(panels):
        mine = [r for r in rows if _label(panel_key, r[panel_key]) == panel]
        combos = sorted({tuple(_label(k, r[k]) for k in line_keys if k != panel_key)
                         for r in mine})  # fmt: skip
        for combo in combos:
            rate, error, held = [], [], []
            for x in xs:
                cell = [
                    r
                    for r in mine
                    if _label(x_key, r[x_key]) == x
                    and tuple(_label(k, r[k]) for k in line_keys if k != panel_key) == combo
                ]
                rate.append(np.mean([bool(r["formation_reached"]) for r in cell]))
                which = "final_slot_error_max" if "time" in combo else "final_side_error_max"
                error.append(np.median([r[which] or np.nan for r in cell]))
                kept = [r["formation_held_fraction"] for r in cell]
                held.append(np.median([np.nan if k is None else k for k in kept]))
            label = ", ".join(combo)
            axes[0, col].plot(xs, rate, marker="o", label=label)
            axes[1, col].plot(xs, error, marker="o", label=label)
            axes[2, col].plot(xs, held, marker="o", label=label)
        axes[0, col].set_title(panel, fontsize=9)
        axes[1, col].set_yscale("log")
        axes[2, col].set_xlabel(x_key.replace("target.path", "target speed [vbar]")
                                .replace("wind.velocity", "wind [vbar]"))  # fmt: skip
    axes[0, 0].set_ylabel("share of runs formed")
    axes[1, 0].set_ylabel("final error (median): slots (time), m (angle)")
    axes[2, 0].set_ylabel("formation held after t_f (median share)")
    axes[0, -1].legend(fontsize=7, loc="lower left")
    return fig


def comms_figure(folder: Path):
    """The comms-study (SPEC R29): one column per law and range, against the loss, one
    line per latency (solid: independent losses, dashed: bursts): the median time to
    formation of the runs that formed, and the median final side error."""
    import numpy as np
    from matplotlib.figure import Figure

    from ctrsim.sweep.store import read_rows

    _, rows = read_rows(folder)
    rows = [r for r in rows if r["status"] == "ok"]
    panels = [(law, rng) for law in ("paper", "phase-lock") for rng in ("{}", '{"range": 20.0}')]
    losses = sorted({r["comms.loss"] for r in rows})
    fig = Figure(figsize=(12.8, 6.4), layout="constrained")
    axes = fig.subplots(2, len(panels), sharex=True, sharey="row", squeeze=False)
    for col, (law, rng) in enumerate(panels):
        mine = [r for r in rows if r["formation.law"] == law and r["comms"] == rng]
        for j, latency in enumerate(sorted({r["comms.latency"] for r in mine})):
            for burst, style in ((1.0, "-"), (5.0, "--")):
                cells = [[r for r in mine if r["comms.loss"] == loss
                          and r["comms.latency"] == latency and r["comms.burst"] == burst]
                         for loss in losses]  # fmt: skip
                times = [np.median([r["time_to_formation"] for r in c if r["formation_reached"]]
                                   or [np.nan]) for c in cells]  # fmt: skip
                errors = [np.median([r["final_side_error_max"] for r in c]) for c in cells]
                label = f"latency {latency:g} s" + (", bursts x5" if burst > 1 else "")
                axes[0, col].plot(losses, times, style, marker="o", color=f"C{j}", label=label)
                axes[1, col].plot(losses, errors, style, marker="o", color=f"C{j}", label=label)
        where = "unlimited range" if rng == "{}" else "range 2 L_g = 20 m"
        axes[0, col].set_title(f"{law}, {where}", fontsize=9)
        axes[1, col].set_yscale("log")
        axes[1, col].set_xlabel("comms.loss")
    axes[0, 0].set_ylabel("time to formation [s] (median, formed runs)")
    axes[1, 0].set_ylabel("final side error [m] (median)")
    axes[0, -1].legend(fontsize=7, loc="lower left")
    return fig


def main() -> None:
    """Regenerate the pictures (and with --sweeps the sweep reports)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sweeps", action="store_true", help="also run the two sweeps")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        pictures(Path(tmp))
        if args.sweeps:
            sweeps(Path(tmp), args.workers)


if __name__ == "__main__":
    main()
