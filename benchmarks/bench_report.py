"""Report benchmark: a 10,000-step run's report page, the agents' map layer included.

Run on demand: python benchmarks/bench_report.py [--scenario NAME] [--t-max S]. Prints
the replay (recomputing the maps), the writing of report.html and its size, then, in
headless Chromium (the browser extra and /usr/bin/chromium), the time from opening the
page to its first frame drawn, and the time of the longest seeks with the map layer on
(first frame to last and back), each the fastest of --repeats.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import ctrsim
from ctrsim.results.replay import map_changes
from ctrsim.scenario import with_overrides
from ctrsim.viz.report import frame_indices, write_report

CHROMIUM = "/usr/bin/chromium"
SEEK = """(v) => {
  const s = document.getElementById("slider"), t = performance.now();
  s.value = v;
  s.dispatchEvent(new Event("input"));
  return (performance.now() - t) / 1000;
}"""  # the slider moved as a user drags it, timed in the page (s)


def _browser_times(page_path: Path, repeats: int) -> tuple[float, float, float]:
    """(open to first frame, seek to the last frame, seek back to the first), seconds."""
    from playwright.sync_api import sync_playwright

    opened, forward, back = [], [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        for _ in range(repeats):
            page = browser.new_page()
            began = time.perf_counter()
            page.goto(page_path.as_uri())
            page.wait_for_selector("#agents tbody tr")
            opened.append(time.perf_counter() - began)
            last = page.get_attribute("#slider", "max")
            for value, into in ((last, forward), ("0", back)):
                into.append(page.evaluate(SEEK, value))
            page.close()
        browser.close()
    return min(opened), min(forward), min(back)


def main() -> None:
    """Print the report's figures for one run."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="paper-fig1")
    parser.add_argument("--t-max", type=float, default=1000.0, help="s (10,000 steps)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    s = with_overrides(ctrsim.load_scenario(args.scenario), {"sim.t_max": args.t_max})
    ctrsim.simulate(s)
    began = time.perf_counter()
    result = ctrsim.simulate(s)
    run_wall = time.perf_counter() - began
    take = frame_indices(len(result.t))
    began = time.perf_counter()
    codes = sum(len(c) for _, frame in map_changes(result, take.tolist()) for c in frame)
    replay_wall = time.perf_counter() - began
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = result.save(Path(tmp) / "run")
        began = time.perf_counter()
        page = write_report(run_dir)
        write_wall = time.perf_counter() - began
        size = page.stat().st_size
        print(f"{s.name}: {len(result.t) - 1} steps, {len(take)} frames; run {run_wall:.2f} s, "
              f"maps replayed {replay_wall:.2f} s ({codes} changes), report written "
              f"{write_wall:.2f} s, {size / 2**20:.2f} MiB")  # fmt: skip
        try:
            opened, forward, back = _browser_times(page, args.repeats)
        except Exception as exc:  # no playwright or no chromium: say so, keep the figures
            print(f"browser timings skipped: {exc!r}")
            return
    print(f"page open to first frame {opened:.3f} s (target: well under 1 s); seek with agent "
          f"0's map: to the last frame {1000 * forward:.1f} ms, back to the first "
          f"{1000 * back:.1f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
