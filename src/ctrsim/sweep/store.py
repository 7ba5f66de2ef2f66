"""DIR/results.sqlite: the rows of a sweep's runs, written as they finish and read back."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path
from typing import Any

from ..results.metric_table import STORED
from .spec import Sweep, SweepError

METRIC_COLUMNS = STORED  # the metric table's stored figures (ctrsim.results.metric_table)


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


class Store:
    """DIR/results.sqlite: one row per run, committed as it arrives."""

    def __init__(self, directory: Path, sweep: Sweep) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        try:
            self.db = sqlite3.connect(directory / "results.sqlite")
            self._open(sweep, directory)
        except sqlite3.Error as exc:
            raise SweepError(f"{directory}: results.sqlite is not a ctrsim sweep ({exc})") from None
        except OSError as exc:  # moving kept trajectories as the sweep grew
            self.db.close()
            raise SweepError(f"{directory}: could not move the kept trajectories of the grown "
                             f"sweep ({exc}); run the sweep again to finish") from None  # fmt: skip
        try:  # a write that changes nothing, rolled back: fail now, not after a first run
            self.db.execute("UPDATE meta SET value = value WHERE key = 'fingerprint'")
            self.db.rollback()
        except sqlite3.Error as exc:
            self.db.close()
            raise SweepError(f"{directory / 'results.sqlite'} cannot be written ({exc}); make it "
                             "writable, or choose another --out") from None  # fmt: skip

    def _open(self, sweep: Sweep, directory: Path) -> None:
        self.keys = sweep.keys
        cols = ["run_id INTEGER PRIMARY KEY", "point INTEGER", "rep INTEGER", "seed TEXT",
                *(f"{_quote(k)}" for k in self.keys), "status TEXT", "error TEXT", "warnings TEXT",
                *(_quote(m) for m in METRIC_COLUMNS)]  # fmt: skip
        self.db.execute(f"CREATE TABLE IF NOT EXISTS runs ({', '.join(cols)})")
        have = {r[1] for r in self.db.execute("PRAGMA table_info(runs)")}
        for m in ("warnings", *METRIC_COLUMNS):  # an older ctrsim's folder lacks newer ones
            if m not in have:
                self.db.execute(f"ALTER TABLE runs ADD COLUMN {_quote(m)}")
        self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        found = self.db.execute("SELECT value FROM meta WHERE key = 'fingerprint'").fetchone()
        if found is None:
            self.db.execute("INSERT INTO meta VALUES ('fingerprint', ?)", (sweep.fingerprint(),))
            self.db.execute(
                "INSERT INTO meta VALUES ('sweep', ?)", (json.dumps(_sweep_json(sweep)),)
            )
            self.db.commit()
        elif found[0] == sweep.fingerprint():
            _finish_moves(directory / "runs")
        else:
            stored = self.db.execute("SELECT value FROM meta WHERE key = 'sweep'").fetchone()
            changed = growth_problems(json.loads(stored[0]), sweep)
            if changed:
                raise SweepError(f"{directory} holds the results of a different sweep: "
                                 f"{'; '.join(changed)}; choose another --out or delete "
                                 "results.sqlite")  # fmt: skip
            self._grow(sweep, directory)

    def _grow(self, sweep: Sweep, directory: Path) -> None:
        """The sweep grew (more runs per point, more grid values): renumber the stored
        runs as the grown sweep numbers them (their seeds stay: a run's seed depends on
        its generator values' places, which growth keeps) and record the new sweep.

        Kept trajectories move with their runs: first to moving-<new id> (a folder of a
        run that was never stored is deleted: it runs again), then, once the database
        has committed, to <new id>; a grow cut short finishes on the next open."""
        index = {tuple(_sql_value(v) for v in point.values()): p
                 for p, point in enumerate(sweep.points)}  # fmt: skip
        columns = "".join(", " + _quote(k) for k in self.keys)
        moves = []
        for run_id, rep, *values in self.db.execute(f"SELECT run_id, rep{columns} FROM runs"):
            p = index[tuple(values)]
            moves.append((run_id, p * sweep.runs_per_point + rep, p))
        for old, _, _ in moves:  # two passes: no id is taken while another moves into it
            self.db.execute("UPDATE runs SET run_id = ? WHERE run_id = ?", (-1 - old, old))
        for old, new, p in moves:
            self.db.execute("UPDATE runs SET run_id = ?, point = ? WHERE run_id = ?",
                            (new, p, -1 - old))  # fmt: skip
        kept = directory / "runs"  # kept trajectories are named by run id
        if kept.is_dir():
            for old, new, _ in moves:
                if (kept / f"{old:06d}").is_dir():
                    (kept / f"{old:06d}").rename(kept / f"moving-{new:06d}")
            for orphan in kept.glob("[0-9][0-9][0-9][0-9][0-9][0-9]"):
                shutil.rmtree(orphan)
        self.db.execute("UPDATE meta SET value = ? WHERE key = 'fingerprint'",
                        (sweep.fingerprint(),))  # fmt: skip
        self.db.execute("UPDATE meta SET value = ? WHERE key = 'sweep'",
                        (json.dumps(_sweep_json(sweep)),))  # fmt: skip
        self.db.commit()
        _finish_moves(kept)

    def done(self) -> set[int]:
        """run_ids already stored."""
        return {r[0] for r in self.db.execute("SELECT run_id FROM runs")}

    def add(self, row: dict[str, Any]) -> None:
        """Insert one run's row and commit."""
        names = ["run_id", "point", "rep", "seed", *self.keys, "status", "error", "warnings",
                 *METRIC_COLUMNS]  # fmt: skip
        values = [_sql_value(row.get(n)) for n in names]
        marks = ", ".join("?" * len(names))
        self.db.execute(f"INSERT OR REPLACE INTO runs ({', '.join(map(_quote, names))}) "
                        f"VALUES ({marks})", values)  # fmt: skip
        self.db.commit()

    def close(self) -> None:
        """Close the database."""
        self.db.close()


def _finish_moves(kept: Path) -> None:
    """Rename the kept trajectories a committed grow left as moving-<id> to <id>."""
    for folder in kept.glob("moving-*") if kept.is_dir() else ():
        folder.rename(kept / folder.name.removeprefix("moving-"))


def _sql_value(v: Any) -> Any:
    """Lists and dicts as JSON; booleans as 0/1; None stays NULL."""
    if isinstance(v, list | dict | tuple):
        return json.dumps(v)
    if isinstance(v, bool):
        return int(v)
    return v


def growth_problems(stored: dict[str, Any], sweep: Sweep) -> list[str]:
    """What differs between the sweep a folder holds (its stored JSON) and sweep, other
    than growth: more runs per point, or new values at the end of a grid key's list.
    Empty when sweep only grows the stored one."""
    new = json.loads(json.dumps(_sweep_json(sweep)))
    problems = []
    for key in ("scenario", "generator", "seed", "perturb"):
        if stored.get(key) != new[key]:
            what = "its text" if key == "scenario" else f"{stored.get(key)!r} -> {new[key]!r}"
            problems.append(f"{key} changed ({what})")
    if new["runs_per_point"] < stored["runs_per_point"]:
        problems.append(f"runs_per_point lowered from {stored['runs_per_point']} to "
                        f"{new['runs_per_point']} (it may only grow)")  # fmt: skip
    old_grid, new_grid = dict(stored["grid"]), dict(new["grid"])
    if list(old_grid) != list(new_grid):
        problems.append(f"the grid keys changed ({list(old_grid)} -> {list(new_grid)})")
        return problems
    generators = [k for k in old_grid if k.startswith("generator.")]
    for key, values in old_grid.items():
        if new_grid[key][: len(values)] != values:
            problems.append(f"grid.{key} was {values} and is {new_grid[key]}: its values "
                            "must stay first, in order; new values go at the end")  # fmt: skip
        elif key in generators[1:] and len(new_grid[key]) > len(values):
            # a point's draw (its seed) counts the generator values in a mixed radix whose
            # first digit alone may grow without moving the others' draws
            problems.append(f"grid.{key} gained values: of the generator keys only the "
                            f"first, {generators[0]}, may gain values (the runs' draws "
                            "depend on how many values the later ones have)")  # fmt: skip
    return problems


def _sweep_json(sweep: Sweep) -> dict[str, Any]:
    return {"name": sweep.name, "scenario": sweep.scenario, "generator": sweep.generator,
            "runs_per_point": sweep.runs_per_point, "seed": sweep.seed,
            "grid": [[k, list(v)] for k, v in sweep.grid], "perturb": sweep.perturb}  # fmt: skip


def read_rows(directory: str | Path) -> tuple[list[tuple[str, list[Any]]], list[dict[str, Any]]]:
    """The grid and every stored row of a sweep folder.

    Parameters
    ----------
    directory : str or path-like
        A folder :func:`run_sweep` wrote.

    Returns
    -------
    grid : list of (str, list)
        (dotted key, its values) pairs, in the sweep's order.
    rows : list of dict
        One per run: run id, point, repetition, seed, the grid values, ``status``
        (``"ok"`` or ``"error"``), the error text, the scenario's warnings (their
        messages joined by " | ", or None) and every metric.

    Raises
    ------
    ctrsim.sweep.SweepError
        If the folder holds no ``results.sqlite``.
    """
    path = Path(directory) / "results.sqlite"
    if not path.is_file():
        raise SweepError(f"{directory}: no results.sqlite (run ctrsim sweep first)")
    db = sqlite3.connect(path)
    try:
        meta = json.loads(db.execute("SELECT value FROM meta WHERE key = 'sweep'").fetchone()[0])
        cur = db.execute("SELECT * FROM runs ORDER BY run_id")
        names = [d[0] for d in cur.description]
        rows = [dict(zip(names, r, strict=True)) for r in cur.fetchall()]
    except (sqlite3.Error, TypeError) as exc:
        raise SweepError(f"{directory}: not a ctrsim sweep folder ({exc})") from None
    finally:
        db.close()
    for row in rows:
        for key in ("path_length", "ranks"):
            if isinstance(row.get(key), str):
                row[key] = json.loads(row[key])
        for key in ("formation_reached", "slot_order_ok"):
            if row.get(key) is not None:
                row[key] = bool(row[key])
    return [(k, v) for k, v in meta["grid"]], rows
