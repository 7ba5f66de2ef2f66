"""
A small sweep and its report
============================

One run shows the behaviour; a sweep gives rates. This sweep draws generated 200 m x
200 m worlds (three agents) at two obstacle densities and runs each with the paper's
memoryless map and with static memory: the same draws at every point, a paired
comparison. It is small to keep the build quick (5 draws per point, ``t_max`` = 400 s
instead of the built-in ``deadlock-study``'s 10 draws at 600 s), so its intervals are
wide; the study itself is in the documentation's studies.

The runs go into a SQLite file in a temporary folder; the report is the same
``report.md`` and figures that ``ctrsim sweep-report`` writes.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from ctrsim.sweep import format_table, read_rows, run_sweep, summarise, sweep_from_dict
from ctrsim.viz.sweep_report import write_sweep_report

sweep = sweep_from_dict(
    {
        "name": "memory-and-density",
        "generator": {"n_agents": 3, "t_max": 400.0},
        "runs_per_point": 5,
        "seed": 3,
        "grid": {
            "sim.memory": ["none", "static"],
            "generator.obstacle_density": [0.05, 0.2],
        },
    }
)
print(f"{sweep.total} runs over {len(sweep.points)} grid points")

with tempfile.TemporaryDirectory() as tmp:
    out = Path(tmp) / "sweep"
    ran, skipped = run_sweep(sweep, out, workers=1, progress=None)
    grid, rows = read_rows(out)
    print(format_table(summarise(grid, rows, sweep.keys)))
    report = write_sweep_report(out)
    pictures = sorted(report.parent.glob("by-*.png"))
    fig, axes = plt.subplots(len(pictures), 1, figsize=(8, 4 * len(pictures)))
    for ax, png in zip(axes, pictures, strict=True):
        ax.imshow(plt.imread(png))
        ax.set_axis_off()
    fig.tight_layout()
