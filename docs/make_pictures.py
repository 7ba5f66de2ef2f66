"""Regenerate the README's pictures in docs/ from the built-in scenarios and
docs/on-the-map (which needs the geo extra), and with --sweeps the sweep reports, so
every picture is what the current code draws.

Run on demand: python docs/make_pictures.py [--sweeps] [--workers N]. The report's
screenshot needs the browser extra and /usr/bin/chromium; without them it is skipped
and said so.
"""

from __future__ import annotations

import argparse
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

    for name in ("deadlock-study", "law-study", "robustness-study"):
        out = tmp / name
        run_sweep(load_sweep(name), out, workers=workers, progress=None)
        write_sweep_report(out)
        target = DOCS / name
        target.mkdir(exist_ok=True)
        for f in [out / "report.md", *out.glob("by-*.png")]:
            shutil.copy(f, target / f.name)
        print(f"{name}: done")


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
