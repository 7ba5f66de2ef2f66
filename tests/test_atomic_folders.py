"""Run folders written whole (issue 31, items 6 and 10): Ctrl-C while a folder is
written leaves it as it was or complete, a failed write leaves no partial file, two
writers into one folder leave a readable one, and no file is written through a link."""

from __future__ import annotations

import errno
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main
from ctrsim.results import atomic
from ctrsim.scenario import with_overrides
from ctrsim.viz.plot import save_figures


@pytest.fixture(scope="module")
def result() -> ctrsim.Result:
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 20.0})
    return ctrsim.simulate(s)


def _leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.parent.rglob("*") if "partial" in p.name)


def test_ctrl_c_while_a_folder_is_written_comes_after_it(result, tmp_path, monkeypatch) -> None:
    """A SIGINT delivered in the middle of writing the trajectory is raised once the
    folder is complete: it reads back (it had no metrics.json and report refused it)."""
    savez = np.savez

    def interrupted(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)  # in this thread: delivered before it returns
        return savez(*args, **kwargs)

    monkeypatch.setattr(np, "savez", interrupted)
    out = tmp_path / "run"
    # the case under test: Python's own SIGINT handler (a first run in a fresh venv once
    # gave its pytest worker another one; the other dispositions have their own tests)
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            result.save(out)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, inherited)
    back = ctrsim.Result.load(out)
    assert np.array_equal(back.positions, result.positions) and not _leftovers(out)


def test_a_new_folder_that_fails_midway_is_not_left(result, tmp_path, monkeypatch) -> None:
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", full)
    out = tmp_path / "run"
    with pytest.raises(OSError, match="No space"):
        result.save(out)
    assert not out.exists() and not _leftovers(out)


def test_a_failed_rewrite_keeps_the_folder_as_it_was(result, tmp_path, monkeypatch) -> None:
    out = result.save(tmp_path / "run")
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def full(path, text):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic.Path, "write_text", lambda self, *a, **k: full(self, a))
    with pytest.raises(OSError, match="No space"):
        result.save(out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not _leftovers(out)


def test_two_writers_into_one_folder_leave_a_readable_one(result, tmp_path) -> None:
    """Two ctrsim run into one --out left a trajectory.npz with a bad CRC in 3 of 4
    trials; each file is now renamed into place whole."""
    out = tmp_path / "run"
    result.save(out)
    errors = []

    def write() -> None:
        try:
            for _ in range(5):
                result.save(out)
        except Exception as exc:  # reported by the assertion below
            errors.append(exc)

    threads = [threading.Thread(target=write) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert np.array_equal(ctrsim.Result.load(out).positions, result.positions)
    assert not _leftovers(out)


def test_no_file_is_written_through_a_link(result, tmp_path) -> None:
    """ctrsim report and plot followed a link planted in a run folder and overwrote the
    file outside it; the link itself is replaced now."""
    out = result.save(tmp_path / "run")
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    for name in ("metrics.json", "report.html", "trajectory.png", "errors.png"):
        (out / name).unlink(missing_ok=True)
        (out / name).symlink_to(victim)
    result.save(out)
    assert main(["report", str(out)]) == 0
    assert main(["plot", str(out), "--kind", "errors", "--out", str(out / "errors.png")]) == 0
    save_figures(result, out)
    assert victim.read_text() == "keep me"
    assert not any((out / n).is_symlink() for n in ("metrics.json", "report.html",
                                                    "trajectory.png", "errors.png"))  # fmt: skip


def test_a_figure_path_without_a_suffix_gets_matplotlibs_format(result, tmp_path) -> None:
    """As savefig does: `ctrsim plot --out fig` writes fig.png (the temporary name's
    suffix must not choose the format)."""
    out = result.save(tmp_path / "run")
    assert main(["plot", str(out), "--kind", "errors", "--out", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ctrl_c_held_where_sigint_is_the_default_still_ends_the_process(tmp_path) -> None:
    """With SIGINT at SIG_DFL (no Python handler), a Ctrl-C held while a folder is
    written still ends the process once the folder is complete."""
    code = (
        "import signal, ctrsim\n"
        "from ctrsim.scenario import with_overrides\n"
        "s = with_overrides(ctrsim.load_scenario('paper-fig1'), {'sim.t_max': 2.0})\n"
        "r = ctrsim.simulate(s)\n"
        "signal.signal(signal.SIGINT, signal.SIG_DFL)\n"
        "import numpy as np\n"
        "savez = np.savez\n"
        "def interrupted(*a, **k):\n"
        "    signal.raise_signal(signal.SIGINT)\n"
        "    return savez(*a, **k)\n"
        "np.savez = interrupted\n"
        f"r.save({str(tmp_path / 'run')!r})\n"
        "print('not reached')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    assert done.returncode == -signal.SIGINT and "not reached" not in done.stdout
    assert ctrsim.Result.load(tmp_path / "run").t[-1] == pytest.approx(2.0)
