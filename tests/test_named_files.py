"""Files a scenario names (issue 31, item 8): an obstacle's geojson is looked for inside
the scenario's own folder, only a regular file of bounded size is read, and no message
quotes the content of a file that is not GeoJSON."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import dump_toml
from ctrsim.scenario.geo_obstacles import MAX_GEOJSON_BYTES

pytest.importorskip("shapely")
pytest.importorskip("pymap3d")

ORIGIN = [47.397, 8.546, 488.0]
TOKEN = "PLANTED-SECRET-4711"


def _scenario(folder: Path, geojson: str) -> Path:
    """paper-fig1 on the Earth in folder/s.toml, with one obstacle from geojson."""
    data = ctrsim.load_scenario("paper-fig1").to_dict()
    data["world"]["geo_origin"] = ORIGIN
    data["obstacles"] = [{"geojson": geojson}]
    path = folder / "s.toml"
    path.write_text(dump_toml(data))
    return path


def _problems(path: Path, **options) -> str:
    with pytest.raises(ctrsim.ScenarioError) as caught:
        ctrsim.load_scenario(path, **options)
    return "\n".join(caught.value.problems)


def _zones(path: Path) -> None:
    """A FeatureCollection with no feature: a GeoJSON file that covers nothing."""
    path.write_text(json.dumps({"type": "FeatureCollection", "features": []}))


def test_a_file_outside_the_folder_needs_the_callers_leave(tmp_path) -> None:
    inside, outside = tmp_path / "scenario", tmp_path / "elsewhere"
    inside.mkdir()
    outside.mkdir()
    _zones(outside / "zones.geojson")
    for name in (str(outside / "zones.geojson"), "../elsewhere/zones.geojson"):
        said = _problems(_scenario(inside, name))
        assert f"obstacles[0].geojson = {name!r} lies outside the scenario's folder" in said
        assert "outside_files=True" in said and "--outside-files" in said
        with pytest.warns(ctrsim.ScenarioWarning, match="covers no grid cell"):
            ctrsim.load_scenario(_scenario(inside, name), outside_files=True)


def test_a_link_out_of_the_folder_is_outside_it(tmp_path) -> None:
    inside = tmp_path / "scenario"
    inside.mkdir()
    _zones(tmp_path / "zones.geojson")
    (inside / "zones.geojson").symlink_to(tmp_path / "zones.geojson")
    assert "lies outside the scenario's folder" in _problems(_scenario(inside, "zones.geojson"))


@pytest.mark.parametrize("device", ["/dev/urandom", "/dev/zero"])
def test_a_device_is_not_read(tmp_path, device) -> None:
    """Named with the caller's leave, a device is refused before it is opened (it made
    validate hang, or grow until it was killed)."""
    said = _problems(_scenario(tmp_path, device), outside_files=True)
    assert f"obstacles[0].geojson = {device!r} is not a regular file" in said


def test_a_fifo_is_not_opened(tmp_path) -> None:
    os.mkfifo(tmp_path / "zones.geojson")  # opening it would block with no writer
    assert "is not a regular file" in _problems(_scenario(tmp_path, "zones.geojson"))


def test_a_file_above_the_bound_is_not_read(tmp_path) -> None:
    with open(tmp_path / "zones.geojson", "wb") as f:
        f.truncate(MAX_GEOJSON_BYTES + 1)  # sparse: nothing is written
    said = _problems(_scenario(tmp_path, "zones.geojson"))
    assert f"has {MAX_GEOJSON_BYTES + 1} bytes, above the {MAX_GEOJSON_BYTES}" in said


@pytest.mark.parametrize("content", [
    json.dumps({"type": TOKEN}),
    json.dumps({"type": "FeatureCollection", "features": [{"type": "Feature",
                "geometry": {"type": TOKEN}}]}),
    f"{TOKEN} is not JSON",
    b"\xff\xfe" + TOKEN.encode(),
])  # fmt: skip
def test_no_message_quotes_a_file_that_is_not_geojson(tmp_path, capsys, content) -> None:
    path = tmp_path / "zones.geojson"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    said = _problems(_scenario(tmp_path, "zones.geojson"))
    assert "obstacles[0]" in said and TOKEN not in said
    assert main(["validate", str(tmp_path / "s.toml")]) == 2
    said = capsys.readouterr()
    assert TOKEN not in said.out + said.err


def test_validate_takes_the_leave_on_the_command_line(tmp_path, capsys) -> None:
    inside = tmp_path / "scenario"
    inside.mkdir()
    _zones(tmp_path / "zones.geojson")
    path = _scenario(inside, "../zones.geojson")
    assert main(["validate", str(path)]) == 2
    assert "--outside-files" in capsys.readouterr().err
    assert main(["validate", str(path), "--outside-files"]) == 0
    assert "covers no grid cell" in capsys.readouterr().out
