"""Command line: ctrsim validate, list, and run with an invalid scenario (exit codes, output)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import ctrsim
from ctrsim.cli.main import main
from texts import BASE_TOML

VALID_TOML = BASE_TOML.replace('name = "base"', 'name = "cli-base"')

# Three independent problems: eps_w <= speed*dt, a start outside the area, target in the obstacle.
INVALID_TOML = (
    VALID_TOML.replace("eps_w = 0.3", "eps_w = 0.05")
    .replace("[10.0, 5.0]", "[150.0, 5.0]")
    .replace("position = [80.0, 80.0]", "position = [45.0, 45.0]")
)


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def _expected_problems(text: str) -> list[str]:
    with pytest.raises(ctrsim.ScenarioError) as info:
        ctrsim.loads_scenario(text)
    return info.value.problems


@pytest.fixture
def valid_file(tmp_path: Path) -> Path:
    """A valid scenario file."""
    return _write(tmp_path, "valid.toml", VALID_TOML)


@pytest.fixture
def invalid_file(tmp_path: Path) -> Path:
    """A scenario file with three bound violations."""
    return _write(tmp_path, "invalid.toml", INVALID_TOML)


# ------------------------------------------------------------------ validate


def test_validate_valid_file_returns_0(valid_file, capsys):
    """validate on a valid file exits 0, says it is valid, and writes nothing to stderr."""
    assert main(["validate", str(valid_file)]) == 0
    out, err = capsys.readouterr()
    assert "cli-base: valid" in out
    assert err == ""


def test_validate_prints_derived_values(valid_file, capsys):
    """validate reports n, the grid, l, l_a, D and the number of steps."""
    main(["validate", str(valid_file)])
    out = capsys.readouterr().out
    for part in ("3 agents", "grid 100 x 100", "l = 8.66", "l_a = 3.33", "D = 22.32", "500 steps"):
        assert part in out


@pytest.mark.parametrize("name", ctrsim.builtin_names())
def test_validate_builtin_name_returns_0(name, capsys):
    """validate accepts a built-in name."""
    assert main(["validate", name]) == 0
    assert "valid" in capsys.readouterr().out


def test_validate_invalid_file_returns_2(invalid_file, capsys):
    """validate on an invalid file exits 2."""
    assert main(["validate", str(invalid_file)]) == 2


def test_validate_prints_every_problem_to_stderr(invalid_file, capsys):
    """Every problem is printed to stderr, after a header with the file and the count."""
    expected = _expected_problems(INVALID_TOML)
    assert len(expected) == 3
    main(["validate", str(invalid_file)])
    out, err = capsys.readouterr()
    assert str(invalid_file) in err
    assert "3 problem(s)" in err
    for problem in expected:
        assert f"  - {problem}" in err
    assert "valid (" not in out


def test_validate_invalid_file_prints_no_traceback(invalid_file, capsys):
    """An invalid scenario is reported without a Python traceback."""
    main(["validate", str(invalid_file)])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    assert "ScenarioError" not in out + err


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        pytest.param("name = \n", "not valid TOML", id="bad-toml"),
        pytest.param(
            VALID_TOML.replace("detection_radius", "detection_raduis"),
            "agents.detection_raduis",
            id="typo",
        ),
        pytest.param(VALID_TOML.replace("radius = 5.0", "radius = nan"), "nan", id="nan"),
        pytest.param(
            VALID_TOML.replace('memory = "none"', 'memory = "forever"'),
            "'none', 'static'",
            id="bad-enum",
        ),
    ],
)
def test_validate_reports_schema_problems(tmp_path, capsys, text, needle):
    """Syntax errors, typos, NaN and bad enums all exit 2 with the problem on stderr."""
    path = _write(tmp_path, "bad.toml", text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err


def test_validate_missing_file_returns_2(tmp_path, capsys):
    """A path that does not exist exits 2 and names the path."""
    path = tmp_path / "nope.toml"
    assert main(["validate", str(path)]) == 2
    assert str(path) in capsys.readouterr().err


def test_validate_unknown_name_returns_2(capsys):
    """A name that is neither a file nor a built-in exits 2 and lists the built-ins."""
    assert main(["validate", "no-such-scenario"]) == 2
    err = capsys.readouterr().err
    for name in ctrsim.builtin_names():
        assert name in err


def test_validate_warning_is_printed_and_exit_is_0(tmp_path, capsys):
    """A scenario with an obstacle inside B(p_g, D) is valid (exit 0) but prints the warning."""
    text = VALID_TOML.replace("corner = [40.0, 40.0]", "corner = [70.0, 60.0]").replace(
        "size = [10.0, 10.0]", "size = [5.0, 5.0]"
    )
    path = _write(tmp_path, "near.toml", text)
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "warning:" in out
    assert "R14" in out


def test_validate_non_utf8_file_returns_2(tmp_path, capsys):
    """A file that is not UTF-8 exits 2 with a message, not a traceback."""
    path = tmp_path / "latin1.toml"
    path.write_bytes(VALID_TOML.replace("A small", "A sm\xe4ll").encode("latin-1"))
    assert main(["validate", str(path)]) == 2


def test_validate_without_file_is_a_usage_error(capsys):
    """validate without FILE is an argparse usage error (exit 2)."""
    with pytest.raises(SystemExit) as info:
        main(["validate"])
    assert info.value.code == 2
    assert "FILE" in capsys.readouterr().err


# ------------------------------------------------------------------ list


def test_list_returns_0(capsys):
    """list exits 0."""
    assert main(["list"]) == 0


def _list_entries(out: str) -> dict[str, str]:
    """Parse `ctrsim list` output: a name at the left margin, its wrapped description after."""
    entries: dict[str, str] = {}
    name = None
    for line in out.splitlines():
        if line and not line[0].isspace():
            name, _, rest = line.partition(" ")
            entries[name] = rest.strip()
        elif name is not None:
            entries[name] += " " + line.strip()
    return entries


@pytest.mark.parametrize("name", ctrsim.builtin_names())
def test_list_prints_each_builtin_with_its_description(name, capsys):
    """Each built-in appears with its (wrapped) description."""
    main(["list"])
    entries = _list_entries(capsys.readouterr().out)
    description = ctrsim.load_scenario(name).description
    assert " ".join(entries[name].split()) == " ".join(description.split())


def test_list_prints_one_entry_per_builtin(capsys):
    """list prints exactly one entry per built-in scenario and sweep, nothing to stderr."""
    from ctrsim.sweep import builtin_sweeps

    main(["list"])
    out, err = capsys.readouterr()
    assert sorted(_list_entries(out)) == sorted(ctrsim.builtin_names() + builtin_sweeps())
    assert err == ""


# ------------------------------------------------------------------ run with an invalid scenario


def test_run_invalid_file_returns_2_with_problems(invalid_file, tmp_path, monkeypatch, capsys):
    """run on an invalid scenario exits 2, lists every problem and writes no run folder."""
    monkeypatch.chdir(tmp_path)
    out_dir = tmp_path / "out"
    assert main(["run", str(invalid_file), "--out", str(out_dir)]) == 2
    err = capsys.readouterr().err
    for problem in _expected_problems(INVALID_TOML):
        assert problem in err
    assert "Traceback" not in err
    assert not out_dir.exists()
    assert not (tmp_path / "runs").exists()


def test_run_bad_override_returns_2(valid_file, tmp_path, monkeypatch, capsys):
    """run --set with a value outside an enumeration exits 2 before simulating."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(valid_file), "--set", "sim.memory=forever"]) == 2
    err = capsys.readouterr().err
    assert "sim.memory" in err
    assert "'forever'" in err
    assert not (tmp_path / "runs").exists()


def test_run_malformed_set_returns_2(valid_file, tmp_path, monkeypatch, capsys):
    """run --set without '=' exits 2 with a message saying what it must look like."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(valid_file), "--set", "sim.memory"]) == 2
    assert "table.key=value" in capsys.readouterr().err


# ------------------------------------------------------------------ the installed command


def _run_module(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ctrsim", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=cwd,
        check=False,
    )


def test_module_help_and_validate_help(tmp_path):
    """python -m ctrsim --help and ctrsim validate --help exit 0 and name their arguments."""
    top = _run_module("--help", cwd=tmp_path)
    assert top.returncode == 0, top.stderr
    for command in ("run", "validate", "list"):
        assert command in top.stdout
    val = _run_module("validate", "--help", cwd=tmp_path)
    assert val.returncode == 0, val.stderr
    assert "FILE" in val.stdout
    assert "built-in name or path" in val.stdout


def test_a_folder_named_like_a_built_in_does_not_hide_it(tmp_path, monkeypatch, capsys):
    """`ctrsim run paper-fig1 --out paper-fig1` leaves a folder paper-fig1 in the working
    directory; the built-in still loads and `ctrsim list` still lists (it said "no such
    scenario file"). A folder of another name, or a missing .toml, is still an error."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper-fig1").mkdir()
    (tmp_path / "mine").mkdir()
    assert ctrsim.load_scenario("paper-fig1").name == "paper-fig1"
    assert main(["list"]) == 0
    assert main(["validate", "mine"]) == 2
    assert main(["validate", "paper-fig1.toml"]) == 2
    assert "no such scenario file" in capsys.readouterr().err


def test_list_into_a_closed_pipe_ends_quietly() -> None:
    """`ctrsim list | head -1`: exit 0 and nothing on stderr (it printed Broken pipe).
    The pipe's reading end is closed before ctrsim writes, so the write must fail."""
    import os

    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run([sys.executable, "-m", "ctrsim", "list"], stdout=write,
                              stderr=subprocess.PIPE, timeout=60)  # fmt: skip
    finally:
        os.close(write)
    assert done.returncode == 0
    assert done.stderr.decode() == ""


def test_an_invalid_sweep_file_exits_2_with_its_problems_on_lines(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('runs_per_point = 0\nseed = -1\nscenario = "paper-fig1"\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "\\n" not in err
    assert [line.strip()[:16] for line in err.splitlines()[1:]] == [
        "- runs_per_point",
        "- seed = -1 must",
    ]


def test_a_sweep_points_problems_are_indented_under_it(tmp_path, capsys):
    """Each invalid grid point is one item; its problems follow it, indented deeper, once."""
    path = tmp_path / "bad.toml"
    path.write_text('scenario = "pocket"\nruns_per_point = 1\nseed = 1\n[grid]\n'
                    '"agents.speed" = [1.0, 50.0]\n"formation.eps_g" = [1.0, -1.0]\n')  # fmt: skip
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.splitlines()[1:]
    points = [ln for ln in lines if ln.startswith("  - grid point")]
    assert len(points) == 3
    assert all(ln.startswith("      - ") for ln in lines if ln not in points)
    assert lines[1] == "      - formation.eps_g = -1 must be > 0"
    assert len(lines) == 3 + 1 + 3 + 3


def test_validate_prints_the_sensing_and_the_place_on_the_earth(tmp_path, capsys):
    """A noisy scenario placed on the Earth: validate says both, with units."""
    import ctrsim
    from ctrsim.scenario import with_overrides

    s = with_overrides(ctrsim.load_scenario("pocket"), {
        "sensing.position_noise": 0.3, "sensing.miss_probability": 0.1,
        "world.geo_origin": [47.4, 8.5, 400.0]})  # fmt: skip
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "sensing: position noise 0.3 m, own position noise 0 m, missed cells 0.1" in out
    assert "on the Earth: origin at 47.4 deg N, 8.5 deg E, 400 m" in out


@pytest.mark.parametrize("sweep", ["deadlock-study", "file"])
def test_validate_checks_a_sweep_as_a_sweep(sweep, tmp_path, capsys):
    """Issue 31, item 7: validate on a sweep file listed 25 bogus scenario problems; it
    checks the sweep (every point's scenario), by file or built-in name."""
    name = sweep
    if sweep == "file":
        name = str(tmp_path / "s.toml")
        Path(name).write_text('scenario = "paper-fig1"\nruns_per_point = 3\nseed = 1\n'
                              '[grid]\n"sim.memory" = ["none", "static"]\n')  # fmt: skip
    assert main(["validate", name]) == 0
    out = capsys.readouterr().out
    assert "a valid sweep (" in out and "unknown" not in out
    if sweep == "file":
        assert "(2 points x 3 runs = 6 runs" in out


def test_validate_names_a_sweeps_problems(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('scenario = "paper-fig1"\nruns_per_point = 2\nseed = 1\n'
                    '[grid]\n"agents.speed" = [1.0, -1.0]\n')  # fmt: skip
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "invalid sweep" in err and "agents.speed = -1" in err
