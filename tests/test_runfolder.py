"""Corrupt run folders: Result.load, ctrsim report and ctrsim plot give
one RunFolderError naming the file and what is wrong, never a traceback."""

from __future__ import annotations

import io
import json
import re
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import with_overrides


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run folder as Result.save writes it."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 5.0})
    return ctrsim.simulate(s).save(tmp_path_factory.mktemp("runs") / "good")


def rewrite_npz(**change: object) -> Callable[[Path], None]:
    """A corruption that rewrites trajectory.npz with arrays changed (None: dropped)."""

    def corrupt(folder: Path) -> None:
        with np.load(folder / "trajectory.npz") as data:
            arrays = {k: data[k] for k in data.files}
        for key, value in change.items():
            if value is None:
                arrays.pop(key)
            else:
                arrays[key] = value(arrays[key]) if callable(value) else value
        np.savez_compressed(folder / "trajectory.npz", **arrays)

    return corrupt


def with_nan(positions: np.ndarray) -> np.ndarray:
    out = positions.copy()
    out[3, 1, 0] = np.nan
    return out


def write(name: str, text: str | bytes) -> Callable[[Path], None]:
    def corrupt(folder: Path) -> None:
        path = folder / name
        path.write_bytes(text if isinstance(text, bytes) else text.encode())

    return corrupt


def truncate(name: str) -> Callable[[Path], None]:
    def corrupt(folder: Path) -> None:
        data = (folder / name).read_bytes()
        (folder / name).write_bytes(data[: len(data) // 2])

    return corrupt


def zip_bomb(folder: Path) -> None:
    """trajectory.npz whose positions' .npy header declares 1e9 x 3 x 2 floats (48 GB)
    over a few bytes: reading the array allocates what the header says."""
    with np.load(folder / "trajectory.npz") as data:
        arrays = {k: data[k] for k in data.files}
    with zipfile.ZipFile(folder / "trajectory.npz", "w") as z:
        for key, a in arrays.items():
            buf = io.BytesIO()
            if key == "positions":
                np.lib.format.write_array_header_1_0(
                    buf, {"descr": "<f8", "fortran_order": False, "shape": (10**9, 3, 2)}
                )
                buf.write(bytes(64))
            else:
                np.save(buf, a)
            z.writestr(f"{key}.npy", buf.getvalue())


DEEP = "[" * 200_000 + "]" * 200_000

CORRUPTIONS = {
    "empty-npz": (write("trajectory.npz", b""), "trajectory.npz: cannot be read"),
    "truncated-npz": (truncate("trajectory.npz"), "trajectory.npz: cannot be read"),
    "no-phase": (rewrite_npz(phase=None), "trajectory.npz: has no 'phase' array"),
    "positions-shape": (rewrite_npz(positions=lambda p: p[:, :2]),
                        "trajectory.npz: positions has shape"),
    "nan-position": (rewrite_npz(positions=with_nan), "NaN or infinite"),
    "t-a-scalar": (rewrite_npz(t=np.float64(0.0)), "t has shape"),
    "events-agent-a-bool": (write("events.jsonl", '{"time": 1.0, "agent": true, "kind": '
                                  '"x", "detail": {}}\n'), "line 1 is not an event"),
    "metrics-no-wall-time": (write("metrics.json", '{"steps": 3}'), "metrics.json: needs"),
    "metrics-a-list": (write("metrics.json", "[1, 2]"), "metrics.json: needs"),
    "metrics-not-json": (write("metrics.json", "{"), "metrics.json: not JSON"),
    "events-a-list": (write("events.jsonl", "[1, 2]\n"), "events.jsonl: line 1 is not an event"),
    "events-no-kind": (write("events.jsonl", '{"time": 1.0, "agent": 0, "detail": {}}\n'),
                       "events.jsonl: line 1 is not an event"),
    "events-not-json": (write("events.jsonl", "{]\n"), "events.jsonl: line 1 is not JSON"),
    "scenario-of-six": (write("scenario.toml", ctrsim.load_scenario("ring-6").to_toml()),
                        "trajectory.npz: positions has shape"),
    "scenario-invalid": (write("scenario.toml", "name = 3\n"), "scenario.toml: not a valid"),
    "scenario-missing": (lambda f: (f / "scenario.toml").unlink(), "missing scenario.toml"),
    "positions-1e300": (rewrite_npz(positions=lambda p: p * 0 + 1e300),
                        "a position lies more than 100 area diagonals"),
    "positions-complex": (rewrite_npz(positions=lambda p: p.astype(complex)),
                          "complex128.. the scenario needs an array of real numbers"),
    "zip-bomb": (zip_bomb, "positions has shape .1000000000, 3, 2. .float64.. the scenario"),
    "metrics-deep": (write("metrics.json", DEEP), "metrics.json: not JSON"),
    "events-deep": (write("events.jsonl", DEEP + "\n"), "events.jsonl: line 1 is not JSON"),
    "event-detail": (write("events.jsonl", '{"time": 0.0, "agent": 0, "kind": "phase_switch", '
                           '"detail": {}}\n'), "line 1: a phase_switch event needs a valid 'rank'"),
    "replan-waypoints": (write("events.jsonl", '{"time": 0.0, "agent": 0, "kind": "replan", '
                               '"detail": {"reason": "initial", "waypoints": "x"}}\n'),
                         "a replan event needs a valid 'waypoints'"),
}  # fmt: skip


@pytest.mark.parametrize("case", CORRUPTIONS)
def test_corrupt_folder_gives_one_clear_error(case: str, good: Path, tmp_path: Path,
                                              capsys) -> None:  # fmt: skip
    """Result.load raises RunFolderError naming the file; report and plot exit 1 with
    that one line on stderr."""
    corrupt, message = CORRUPTIONS[case]
    folder = tmp_path / case
    shutil.copytree(good, folder)
    corrupt(folder)
    with pytest.raises(ctrsim.RunFolderError, match=message):
        ctrsim.Result.load(folder)
    for command in (["report", str(folder)], ["plot", str(folder), "--kind", "errors"]):
        assert main(command) == 1
        err = capsys.readouterr().err
        assert re.search(message.split(":")[0], err) and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1


def test_the_good_folder_still_loads_exactly(good: Path) -> None:
    """The checks refuse nothing Result.save writes: arrays and events come back."""
    r = ctrsim.Result.load(good)
    with np.load(good / "trajectory.npz") as data:
        assert r.positions.tobytes() == data["positions"].tobytes()
    lines = (good / "events.jsonl").read_text().splitlines()
    assert [json.loads(e.to_json()) for e in r.events] == [json.loads(x) for x in lines]


def test_a_folder_written_under_looser_bounds_reads_with_a_warning(tmp_path) -> None:
    """Issue 31, item 11: Result.load re-validated a folder with today's bounds and
    refused one saved before them; it reads the scenario as run, with a warning naming
    the bound (wind.gust's headway bound came after such runs)."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 5.0})
    out = ctrsim.simulate(s).save(tmp_path / "run")
    text = (out / "scenario.toml").read_text()
    gusty = "[wind]\ngust = 5.0"
    changed = text.replace("[wind]", gusty) if "[wind]" in text else f"{text}\n{gusty}\n"
    (out / "scenario.toml").write_text(changed)
    with pytest.warns(ctrsim.ScenarioWarning, match=r"read as written, though it breaks a "
                      r"bound of this version: wind.gust = 5"):  # fmt: skip
        back = ctrsim.Result.load(out)
    assert back.scenario.wind.gust == 5.0 and len(back.t) == 51
    with pytest.raises(ctrsim.ScenarioError, match=r"wind\.gust = 5"):
        ctrsim.load_scenario(out / "scenario.toml")
