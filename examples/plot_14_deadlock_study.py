"""
The deadlock study, from its stored results
===========================================

The built-in sweep ``deadlock-study`` (120 runs: memory none or static, the Remark-3
heuristic off or on, three obstacle densities, ten draws each) takes about 20 s on 2
cores, so this example does not run it again: it reads the ``report.md`` that
``ctrsim sweep-report`` stored in ``docs/deadlock-study/`` and draws the success rate of
every grid point with its 95 % Wilson interval. To run the sweep yourself::

    ctrsim sweep deadlock-study --out sweeps/dl && ctrsim sweep-report sweeps/dl
"""

import re
from pathlib import Path

import matplotlib.pyplot as plt

# the gallery runs each example in its own folder, examples/
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
STUDY = HERE.parent / "docs" / "deadlock-study"
text = (STUDY / "report.md").read_text(encoding="utf-8")
table = text.split("## Every grid point", 1)[1].strip().splitlines()
header = [c.strip() for c in table[0].strip("|").split("|")]
rows = [dict(zip(header, (c.strip() for c in line.strip("|").split("|")), strict=True))
        for line in table[2:] if line.startswith("|")]  # fmt: skip
print(f"{len(rows)} grid points, {sum(int(r['runs']) for r in rows)} runs")


def rate(cell):
    """'0.8 [0.49, 0.943]' -> (0.8, 0.49, 0.943)."""
    value, lo, hi = map(float, re.match(r"(\S+) \[(\S+), (\S+)\]", cell).groups())
    return value, lo, hi


fig, ax = plt.subplots(figsize=(8, 4.5))
settings = sorted({(r["sim.memory"], r["sim.deadlock"]) for r in rows})
for k, (memory, deadlock) in enumerate(settings):
    mine = [r for r in rows if (r["sim.memory"], r["sim.deadlock"]) == (memory, deadlock)]
    x = [float(r["generator.obstacle_density"]) + 0.004 * (k - 1.5) for r in mine]
    v, lo, hi = zip(*(rate(r["success_rate"]) for r in mine), strict=True)
    ax.errorbar(x, v, yerr=[[a - b for a, b in zip(v, lo, strict=True)],
                            [b - a for a, b in zip(v, hi, strict=True)]],
                marker="o", capsize=3, label=f"memory {memory}, deadlock {deadlock}")  # fmt: skip
ax.set_xlabel("generator.obstacle_density")
ax.set_ylabel("success rate (95 % Wilson interval)")
ax.set_title("deadlock-study, as stored in docs/deadlock-study/report.md")
ax.legend(fontsize=8, loc="lower left")
