"""Hostile text from scenario files: a name cannot escape the output folder, and nothing a
scenario says reaches the terminal as control characters or bidirectional marks."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ctrsim.cli.main import main
from ctrsim.terminal import folder_name, printable
from texts import BASE_TOML

HOSTILE = "a\x1b[31mred\x07\u202eevil\nline"


def scenario_file(tmp_path: Path, name: str, **extra: str) -> Path:
    """BASE_TOML with another name (a TOML basic string: escapes as TOML writes them)."""
    quoted = name.encode("unicode_escape").decode("ascii").replace('"', '\\"')
    quoted = quoted.replace("\\x", "\\u00")
    text = BASE_TOML.replace('name = "base"', f'name = "{quoted}"').replace(
        "t_max = 50.0", "t_max = 1.0"
    )
    for old, new in extra.items():
        text = text.replace(old, new)
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("name", "folder"),
    [("../../x", "_.._x-"), ("/tmp/evil", "_tmp_evil-"), ("..", "unnamed-"), (".", "unnamed-"),
     ("ok-name_1.2", "ok-name_1.2"), ("a" * 300, "a" * 87 + "-"), ("..hidden", "hidden-")],
)  # fmt: skip
def test_folder_name_is_one_safe_folder(name: str, folder: str) -> None:
    """Separators and other characters become '_', no leading dot, bounded length; a
    name that was changed ends in a tag of its own (12 hex digits of its SHA-256)."""
    got = folder_name(name)
    assert len(got) <= 100 and not got.startswith(".") and "/" not in got
    if folder.endswith("-"):
        assert got.startswith(folder) and re.fullmatch(r"[0-9a-f]{12}", got[len(folder) :])
    else:
        assert got == folder


def test_folder_names_of_different_names_differ() -> None:
    """Issue 31, item 11: "a b" and "a/b" both gave a_b; a name shaped like a tagged
    one is tagged too."""
    names = ["a b", "a/b", "a_b", "a\\b", "a" * 300, "a" * 301, ".a", "a", "",
             folder_name("a b")]  # fmt: skip
    assert len({folder_name(n) for n in names}) == len(names)


def test_printable_doubles_a_backslash() -> None:
    """A name that spells out an escape is not shown as the escaped character."""
    assert printable("a\\x1b") == "a\\\\x1b" and printable("a\x1b") == "a\\x1b"


@pytest.mark.parametrize("name", ["../../x", "/tmp/evil-ctrsim", "..", "a/b"])
def test_run_without_out_stays_in_runs(name: str, tmp_path: Path, monkeypatch) -> None:
    """ctrsim run with no --out writes runs/<one folder>, whatever the scenario's name."""
    work = tmp_path / "work" / "deep"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    path = scenario_file(tmp_path, name)
    assert main(["run", str(path)]) == 0
    written = [p for p in tmp_path.rglob("*") if p.is_file() and p != path]
    assert written and all(p.is_relative_to(work / "runs") for p in written)
    assert {p.relative_to(work / "runs").parts[0] for p in written} == {folder_name(name)}
    assert not Path("/tmp/evil-ctrsim").exists()


def test_printable_escapes_controls_and_bidi_marks() -> None:
    """ESC, BEL, newline and U+202E come out as escapes; ordinary text as it was."""
    assert printable(HOSTILE) == "a\\x1b[31mred\\x07\\u202eevil\\nline"
    assert printable("Größe 3 µm, naïve") == "Größe 3 µm, naïve"


def test_printable_shows_zero_width_characters_and_line_separators() -> None:
    """Zero-width characters (which hide text) and U+2028/U+2029 come out as escapes."""
    hidden = "ad\u200bmin\u200dx\u2060y\ufeffz\u2028w\u2029v"
    assert printable(hidden) == "ad\\u200bmin\\u200dx\\u2060y\\ufeffz\\u2028w\\u2029v"


@pytest.mark.parametrize("command", ["validate", "run"])
def test_validate_and_run_print_no_control_characters(
    command: str, tmp_path: Path, capsys, monkeypatch
) -> None:
    """The hostile name is printed escaped on stdout and stderr alike."""
    monkeypatch.chdir(tmp_path)
    assert main([command, str(scenario_file(tmp_path, HOSTILE))]) == 0
    out = capsys.readouterr()
    for stream in (out.out, out.err):
        assert not any(c in stream for c in "\x1b\x07\u202e")
    assert "\\x1b[31mred" in out.out


def test_errors_and_warnings_print_escaped(tmp_path: Path, capsys) -> None:
    """An invalid scenario with a hostile name: its problem list is escaped too."""
    path = scenario_file(tmp_path, HOSTILE, **{"eps_w = 0.3": "eps_w = 0.01"})
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "agents.eps_w" in err and not any(c in err for c in "\x1b\x07\u202e")


def test_co_located_and_too_close_starts_are_refused(tmp_path: Path, capsys) -> None:
    """Starts closer than l_a - eps_a, the least distance the formation keeps: exit 2,
    the reason given."""
    path = scenario_file(tmp_path, "close", **{"[10.0, 5.0]": "[5.0, 5.0]",
                                               "[5.0, 10.0]": "[5.0, 7.0]"})  # fmt: skip
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "agents.starts[0] = [5, 5] and agents.starts[1] = [5, 5] are 0 m apart" in err
    assert "agents.starts[0] = [5, 5] and agents.starts[2] = [5, 7] are 2 m apart" in err
    assert "closer than l_a - eps_a" in err


def test_a_run_progress_waits_and_draws_on_a_terminal_only(monkeypatch, capsys) -> None:
    """RunProgress draws nothing before `after` seconds nor off a terminal; on one it
    draws the bar with the rate, at most ten times a second, and close() ends the line."""
    import sys

    from ctrsim import terminal

    clock = iter([0.0, 1.0, 5.0, 5.05, 6.0, 0.0, 10.0])  # the bar, then the quiet one
    monkeypatch.setattr(terminal.time, "perf_counter", lambda: next(clock))
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    bar = terminal.RunProgress("run ", after=3.0)  # started at 0 s
    bar(100, 1000)  # 1 s: too soon
    assert capsys.readouterr().err == ""
    bar(500, 1000)  # 5 s: drawn
    bar(600, 1000)  # 5.05 s: too soon after the last
    bar(700, 1000)  # 6 s: drawn
    bar.close()
    err = capsys.readouterr().err
    assert err.count("\r") == 2 and "500/1000 steps, 100 steps/s" in err
    assert "700/1000 steps, 117 steps/s" in err and err.endswith("\n")
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    quiet = terminal.RunProgress("run ", after=0.0)
    quiet(10, 20)
    quiet.close()
    assert capsys.readouterr().err == ""
