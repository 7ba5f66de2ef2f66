"""The HTML report of a run folder: self-contained, complete, decimated, safely embedded."""

from __future__ import annotations

import base64
import hashlib
import html
import json
import re

import numpy as np
import pytest

import ctrsim
from ctrsim.results.metric_table import UNITS
from ctrsim.scenario import with_overrides
from ctrsim.viz.report import MAX_FRAMES, embed_json, format_metric, frame_indices, write_report

DATA = re.compile(r'<script type="application/json" id="run-data">(.*?)</script>', re.S)


def _run(tmp_path_factory, name: str, overrides: dict, folder: str):
    """Simulate a built-in scenario with overrides and save its run folder."""
    scenario = with_overrides(ctrsim.load_scenario(name), overrides)
    result = ctrsim.simulate(scenario)
    return result, result.save(tmp_path_factory.mktemp(folder))


def _embedded(page: str) -> dict:
    """The replay data embedded in a report page."""
    return json.loads(DATA.search(page).group(1))


@pytest.fixture(scope="module")
def pocket(tmp_path_factory):
    """A 600-step pocket run: its Result, its folder and its report."""
    result, run_dir = _run(tmp_path_factory, "pocket", {"sim.t_max": 60.0}, "pocket")
    return result, run_dir, write_report(run_dir)


def test_report_is_written_in_the_run_folder(pocket) -> None:
    """Default location run_dir/report.html; a given path (new folders included) is used."""
    _, run_dir, path = pocket
    assert path == run_dir / "report.html"
    assert path.stat().st_size > 0
    other = write_report(run_dir, run_dir / "elsewhere" / "r.html")
    assert other == run_dir / "elsewhere" / "r.html"
    assert other.read_text(encoding="utf-8") == path.read_text(encoding="utf-8")


def test_report_needs_no_network(pocket) -> None:
    """No URL at all, no external script, stylesheet or image: everything is inline."""
    page = pocket[2].read_text(encoding="utf-8")
    assert "http://" not in page and "https://" not in page
    assert not re.search(r"<script[^>]*\bsrc\s*=", page)
    assert not re.search(r"<link[^>]*\bhref\s*=\s*[\"'](?!data:)", page)
    assert not re.search(r"@import|url\(", page)
    sources = re.findall(r"<img[^>]*\bsrc=\"([^\"]*)\"", page)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)


def test_report_embeds_the_three_series_figures(pocket) -> None:
    """One inline PNG for each of errors, distances and phases."""
    page = pocket[2].read_text(encoding="utf-8")
    for kind in ("errors", "distances", "phases"):
        match = re.search(rf'<img id="series-{kind}"[^>]*src="data:image/png;base64,([^"]+)"', page)
        assert match, kind
        png = base64.b64decode(match.group(1))
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 10_000, kind


def test_report_shows_every_metric_and_the_scenario(pocket) -> None:
    """Each metrics.json entry has a row with its value and unit; the verdicts head the
    page; scenario.toml is there verbatim."""
    _, run_dir, path = pocket
    page = path.read_text(encoding="utf-8")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key, value in metrics.items():
        row = re.search(rf'<tr data-key="{key}"><th>{key}</th><td>([^<]*)</td><td>([^<]*)</td>',
                        page)  # fmt: skip
        assert row, key
        assert html.unescape(row.group(1)) == format_metric(value), key
        assert row.group(2) == UNITS.get(key, ""), key
    assert UNITS["min_interagent_distance"] == "m" and UNITS["time_to_formation"] == "s"
    assert "<tr><th>safety</th><td>ok: least inter-agent distance" in page
    assert "<tr><th>not arrived</th><td>agent 0 never entered B(p_g, D = 44.6 m)" in page
    assert format_metric(metrics["replans"]) == str(metrics["replans"])
    toml = (run_dir / "scenario.toml").read_text()
    assert html.escape(toml) in page


@pytest.mark.parametrize(
    ("value", "shown"),
    [(True, "true"), (None, "null"), (7, "7"), (0.004972725699966318, "0.00497273"),
     (800.0000000000784, "800"), ([3, 1, 2], "3, 1, 2"), ([1.5, 2.25], "1.5, 2.25")],
)  # fmt: skip
def test_format_metric(value, shown) -> None:
    """Floats to 6 significant digits, JSON spellings for booleans and null, lists joined."""
    assert format_metric(value) == shown


def test_embedded_replay_matches_the_run(pocket) -> None:
    """A short run is embedded frame by frame, to the centimetre; plans are the replans."""
    result, _, path = pocket
    data = _embedded(path.read_text(encoding="utf-8"))
    assert data["t"] == pytest.approx(result.t.tolist())
    for i, agent in enumerate(data["agents"]):
        np.testing.assert_allclose(agent["x"], result.positions[:, i, 0], atol=0.005)
        np.testing.assert_allclose(agent["y"], result.positions[:, i, 1], atol=0.005)
        assert agent["z"] is None
        assert agent["phase"] == "".join(str(p) for p in result.phase[:, i])
        replans = result.events_of("replan", i)
        assert 1 <= len(agent["plans"]) <= len(replans)
        first = np.asarray(replans[0].detail["waypoints"]).reshape(-1)
        np.testing.assert_allclose(agent["plans"][0][1], first, atol=0.005)
        last = np.asarray(replans[-1].detail["waypoints"]).reshape(-1)
        np.testing.assert_allclose(agent["plans"][-1][1], last, atol=0.005)
    assert data["obstacles"] == [[*o.corner, *o.size, o.kind] for o in result.scenario.obstacles]


@pytest.mark.parametrize("n", [1, 2, 1999, 2000, 2001, 4001, 10001, 12345])
def test_frame_indices(n) -> None:
    """At most MAX_FRAMES indices, first and last kept, increasing at a fixed stride."""
    take = frame_indices(n)
    if n <= MAX_FRAMES:
        assert len(take) == n
    else:
        assert MAX_FRAMES // 2 < len(take) <= MAX_FRAMES
    assert take[0] == 0 and take[-1] == n - 1
    steps = np.diff(take)
    assert (steps > 0).all()
    if len(steps) > 1:
        assert len(set(steps[:-1].tolist())) == 1


@pytest.mark.slow
def test_long_run_is_decimated_and_its_data_untouched(tmp_path_factory) -> None:
    """10,000 steps: at most MAX_FRAMES frames embedded, the run folder's files unchanged."""
    result, run_dir = _run(tmp_path_factory, "pocket", {"sim.t_max": 1000.0}, "long")
    assert len(result.t) == 10_001
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in run_dir.iterdir()}
    path = write_report(run_dir)
    after = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in run_dir.iterdir()}
    assert after.pop("report.html") and after == before
    data = _embedded(path.read_text(encoding="utf-8"))
    assert 1000 <= len(data["t"]) <= MAX_FRAMES
    assert data["t"][0] == 0.0 and data["t"][-1] == pytest.approx(1000.0)
    assert all(len(a["x"]) == len(data["t"]) == len(a["phase"]) for a in data["agents"])
    assert path.stat().st_size < 2_000_000


def test_3d_run_reports_the_top_view_and_z(tmp_path_factory) -> None:
    """paper-fig3: x and y replayed, z embedded for the labels."""
    result, run_dir = _run(tmp_path_factory, "paper-fig3", {"sim.t_max": 30.0}, "fig3")
    assert result.positions.shape[-1] == 3
    page = write_report(run_dir).read_text(encoding="utf-8")
    data = _embedded(page)
    assert data["dim"] == 3
    for i, agent in enumerate(data["agents"]):
        np.testing.assert_allclose(agent["z"], result.positions[:, i, 2], atol=0.005)
    assert "3D" in page


def test_embedded_json_cannot_close_the_script(tmp_path_factory) -> None:
    """A name or description holding "</script>" stays text, in HTML and in the JSON."""
    evil = "</script><script>alert(1)</script><!-- & >"
    _, run_dir = _run(
        tmp_path_factory, "pocket", {"sim.t_max": 5.0, "name": evil, "description": evil}, "evil"
    )
    page = write_report(run_dir).read_text(encoding="utf-8")
    assert "alert(1)</script>" not in page and "<script>alert" not in page
    assert page.count("</script>") == 2  # the data and the replay code
    assert _embedded(page)["name"] == evil


def test_embed_json_escapes_markup() -> None:
    """The text has no "<", ">" or "&" and reads back to the same data."""
    data = {"a": "</script><!--", "b": [1.5, "&amp;"]}
    text = embed_json(data)
    assert not set("<>&") & set(text)
    assert json.loads(text) == data
