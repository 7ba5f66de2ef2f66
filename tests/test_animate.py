"""Animations and time-series plots of a run folder (ctrsim animate, ctrsim plot)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import with_overrides
from ctrsim.viz.animate import animate, formed_end, frame_times, render_frames
from ctrsim.viz.writers import GifWriter, _palette


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> ctrsim.Result:
    """pocket for 60 s, saved to a run folder."""
    r = ctrsim.simulate(with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 60.0}))
    r.save(tmp_path_factory.mktemp("short"))
    return r


@pytest.fixture(scope="module")
def long_run_dir(tmp_path_factory):
    """A 10,000-step run folder (pocket for 1,000 s)."""
    folder = tmp_path_factory.mktemp("long")
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 1000.0})
    ctrsim.simulate(s).save(folder)
    return folder


@pytest.mark.parametrize(("fps", "speed", "frames"), [(10, 6.0, 101), (15, None, 301), (4, 60, 5)])
def test_frame_count_is_duration_times_fps(short_run, fps, speed, frames) -> None:
    """Frames = floor(T / speed * fps) + 1; the default plays the run in 20 s."""
    times = frame_times(short_run, fps, speed)
    assert len(times) == frames
    assert times[0] == 0.0 and times[-1] <= short_run.t[-1] + 1e-9


def test_gif_has_every_frame_and_frames_change(short_run, tmp_path) -> None:
    """The GIF holds one frame per frame time; the first and last frames differ."""
    out = animate(short_run, tmp_path / "a.gif", fps=5, speed=6.0, dpi=50, progress=None)
    with Image.open(out) as im:
        assert im.n_frames == len(frame_times(short_run, 5, 6.0)) == 51
        first = np.asarray(im.convert("RGB"))
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert first.shape == last.shape
    assert (first != last).any(axis=-1).mean() > 0.001


def test_frames_show_agents_moving(short_run) -> None:
    """Consecutive rendered frames differ where the agents move, and only a little."""
    a, b = list(render_frames(short_run, np.array([10.0, 30.0]), dpi=50))
    changed = (a != b).any(axis=-1).mean()
    assert 0.0005 < changed < 0.5


def test_bad_arguments_are_clear_errors(short_run, tmp_path) -> None:
    """A wrong suffix, fps or speed is a ValueError naming it."""
    with pytest.raises(ValueError, match=r"must be a \.gif or an \.mp4"):
        animate(short_run, tmp_path / "a.avi", progress=None)
    with pytest.raises(ValueError, match="fps = 0"):
        frame_times(short_run, 0, None)
    with pytest.raises(ValueError, match="speed = -1"):
        frame_times(short_run, 10, -1.0)


def test_mp4_without_extra_gives_install_hint(short_run, tmp_path, monkeypatch) -> None:
    """MP4 needs the video extra; without it the error says how to install it."""
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import imageio_ffmpeg fails
    with pytest.raises(ctrsim.CtrsimError, match=r'pip install "ctrsim\[video\]"'):
        animate(short_run, tmp_path / "a.mp4", progress=None)
    assert not (tmp_path / "a.mp4").exists()


def test_mp4_with_extra(short_run, tmp_path) -> None:
    """With imageio-ffmpeg an MP4 of the right frame count is written."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = animate(short_run, tmp_path / "a.mp4", fps=5, speed=6.0, dpi=50, progress=None)
    reader = imageio_ffmpeg.read_frames(str(out))
    next(reader)
    assert sum(1 for _ in reader) == 51


PEAK = """
import resource, sys
import ctrsim
from ctrsim.viz.animate import animate
r = ctrsim.Result.load(sys.argv[1])
animate(r, sys.argv[2], fps=float(sys.argv[3]), speed=10.0, dpi=40, progress=None)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


@pytest.mark.slow  # an animation rendered whole
def test_gif_memory_stays_flat(long_run_dir, tmp_path) -> None:
    """A 10,000-step run: 10x more frames cost no more than a few MiB of peak memory."""
    peaks = {}
    for fps in (0.25, 2.5):  # 26 and 251 frames
        out = subprocess.run(
            [sys.executable, "-c", PEAK, str(long_run_dir), str(tmp_path / f"{fps}.gif"), str(fps)],
            capture_output=True, text=True, check=True, timeout=600,
        )  # fmt: skip
        peaks[fps] = int(out.stdout.split()[-1]) / 1024  # MiB
    with Image.open(tmp_path / "2.5.gif") as im:
        assert im.n_frames == 251
    # 225 more frames of 256 x 256 RGB held in memory would add over 40 MiB
    assert peaks[2.5] - peaks[0.25] < 15, peaks


@pytest.mark.parametrize("kind", ["errors", "distances", "phases"])
def test_plot_command_writes_png(short_run, tmp_path, kind) -> None:
    """ctrsim plot RUN_DIR --kind K writes a PNG (default RUN_DIR/K.png)."""
    run_dir = tmp_path / "run"
    short_run.save(run_dir)
    assert main(["plot", str(run_dir), "--kind", kind]) == 0
    with Image.open(run_dir / f"{kind}.png") as im:
        assert im.size[0] > 400
        assert len(set(np.asarray(im.convert("L")).ravel().tolist())) > 10


def test_animate_command_and_bad_folder(short_run, tmp_path, capsys) -> None:
    """ctrsim animate writes RUN_DIR/animation.gif; a non-run folder exits 1 clearly."""
    run_dir = tmp_path / "run"
    short_run.save(run_dir)
    assert main(["animate", str(run_dir), "--fps", "2", "--speed", "30"]) == 0
    with Image.open(run_dir / "animation.gif") as im:
        assert im.n_frames == 5
    assert main(["animate", str(tmp_path / "nothing")]) == 1
    assert "not a run folder" in capsys.readouterr().err


@pytest.mark.slow  # an animation rendered whole
def test_run_with_animate_flag(tmp_path) -> None:
    """ctrsim run --animate writes the animation next to the run files."""
    out = tmp_path / "r"
    assert main(["run", "pocket", "--out", str(out), "--set", "sim.t_max=10", "--animate"]) == 0
    assert (out / "animation.gif").stat().st_size > 0
    assert json.loads((out / "metrics.json").read_text())["steps"] == 100


def test_report_command_and_run_flag(short_run, tmp_path, capsys) -> None:
    """ctrsim report RUN_DIR writes report.html; run --report does it after the run."""
    run_dir = tmp_path / "run"
    short_run.save(run_dir)
    assert main(["report", str(run_dir)]) == 0
    assert (run_dir / "report.html").read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert main(["report", str(tmp_path / "nothing")]) == 1
    out = tmp_path / "r"
    assert main(["run", "pocket", "--out", str(out), "--set", "sim.t_max=10", "--report"]) == 0
    assert (out / "report.html").stat().st_size > 10_000


def test_remaining_plan_replays_the_leg_rule() -> None:
    """The plan drawn is the rest of law (9)'s route: no waypoint skipped before reached."""
    from ctrsim.viz.animate import remaining_plan

    s = ctrsim.load_scenario("paper-fig1")  # eps_w = 0.5, the point model
    w = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    on_the_way = np.array([[0.0, 0.0], [4.0, 0.0], [8.0, 0.0]])
    np.testing.assert_array_equal(remaining_plan(w, on_the_way, s), [[8, 0], [10, 0], [10, 10]])
    past_corner = np.array([[0.0, 0.0], [10.0, 0.2], [10.0, 3.0]])
    np.testing.assert_array_equal(remaining_plan(w, past_corner, s), [[10, 3], [10, 10]])


def test_remaining_plan_of_a_fixed_wing_follow_the_engines_reach_and_crossing() -> None:
    """A fixed-wing counts a waypoint reached within max(eps_w, R_min) or once past it
    (SPEC R18b), as the step does: 2 m from W_2 with R_min = 3 m, or beyond the line
    through it, W_2 is done (the point model, eps_w = 0.5 m, still flies to it)."""
    from ctrsim.viz.animate import remaining_plan

    point = ctrsim.load_scenario("paper-fig1")
    wing = ctrsim.load_scenario("fixed-wing-fig1")  # R_min = 3 m
    w = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    near = np.array([[0.0, 0.0], [8.0, 0.0]])  # 2 m short of W_2
    np.testing.assert_array_equal(remaining_plan(w, near, point), [[8, 0], [10, 0], [10, 10]])
    np.testing.assert_array_equal(remaining_plan(w, near, wing), [[8, 0], [10, 10]])
    beyond = np.array([[0.0, 0.0], [6.0, -5.0], [11.0, -5.0]])  # past x = 10, 5 m off
    np.testing.assert_array_equal(remaining_plan(w, beyond, wing), [[11, -5], [10, 10]])
    assert len(remaining_plan(w, beyond, point)) == 3


def test_remaining_plan_agree_with_the_engines_leg_along_a_run() -> None:
    """Replayed along the recorded path from each plan, the rule gives the leg the
    compiled step flew to, at every 50th step of a fixed-wing run in wind."""
    from ctrsim.viz.animate import remaining_plan

    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"sim.t_max": 150.0})
    sim = ctrsim.Simulation(s)
    checked = 0
    for k in range(1, s.steps):
        sim.step()
        if k % 50:
            continue
        result, plans = sim.result(), sim._run.state.plans
        for i in range(s.n_agents):
            made = [e for e in result.events_of("replan", i) if e.time <= (k - 1) * s.sim.dt]
            if not made or result.phase[k - 1, i] != 1:
                continue
            waypoints = np.array(made[-1].detail["waypoints"])
            since = round(made[-1].time / s.sim.dt)
            ahead = remaining_plan(waypoints, result.positions[since:k, i, :2], s)
            assert len(ahead) - 1 == len(waypoints) - int(plans.leg[i]), (k, i)
            checked += 1
    assert checked > 10


def test_gif_frames_decode_to_the_frames_drawn(short_run, tmp_path) -> None:
    """Each GIF frame, stored as the rectangle that changed with the rest transparent,
    decodes to exactly the drawn frame in the GIF's palette; a frame equal to the one
    before costs a few bytes."""
    frames = list(render_frames(short_run, np.array([0.0, 10.0, 10.0, 30.0, 60.0]), dpi=40))
    palette = Image.new("P", (1, 1))
    palette.putpalette(_palette())
    out = tmp_path / "f.gif"
    writer = GifWriter(out, (frames[0].shape[1], frames[0].shape[0]), fps=10)
    sizes = []
    for frame in frames:
        writer.add(frame)
        writer.fh.flush()
        sizes.append(out.stat().st_size)
    writer.close()
    assert sizes[2] - sizes[1] < 40, "an unchanged frame"
    assert sizes[3] - sizes[2] < sizes[0] / 2, "a frame where only the agents moved"
    with Image.open(out) as im:
        for k, frame in enumerate(frames):
            im.seek(k)
            want = Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE)
            assert np.array_equal(np.asarray(im.convert("RGB")), np.asarray(want.convert("RGB")))


def test_until_formed_ends_once_the_formation_held(tmp_path) -> None:
    """paper-fig1 forms at 320.7 s and holds one revolution (62.8 s): the animation that
    stops then has frames up to 383.5 s; a run that never forms keeps all its frames."""
    formed = ctrsim.simulate(ctrsim.load_scenario("paper-fig1"))
    assert formed_end(formed) == pytest.approx(320.7 + 2 * np.pi * 10.0)
    times = frame_times(formed, 10, 40.0, formed_end(formed))
    assert len(times) == int(383.5185 / 4.0) + 1 and times[-1] <= 383.52
    never = ctrsim.simulate(with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 30.0}))
    assert formed_end(never) == 30.0
    out = tmp_path / "u.gif"
    assert main(["run", "paper-fig1", "--out", str(tmp_path / "r")]) == 0
    args = ["animate", str(tmp_path / "r"), "--until-formed", "--speed", "40", "--fps", "1"]
    assert main([*args, "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.n_frames == int(383.5185 / 40.0) + 1


def test_frames_have_a_legend() -> None:
    """The animation's figure names the agents, the target, C, B and the plan."""
    from ctrsim.viz.animate import _Frames

    r = ctrsim.simulate(with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 5.0}))
    legend = _Frames(r, dpi=40).fig.axes[0].get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts == ["agent 0", "agent 1", "agent 2", "target", "C(p_g, L_g)", "B(p_g, D)",
                     "plan ahead"]  # fmt: skip


def test_a_failed_animation_leaves_no_file(short_run, tmp_path, monkeypatch) -> None:
    """A failure while rendering leaves neither the output nor a partial file behind."""
    import ctrsim.viz.animate as anim

    real = anim.render_frames

    def failing(*args, **kwargs):
        for n, frame in enumerate(real(*args, **kwargs)):
            if n == 3:
                raise RuntimeError("planted")
            yield frame

    monkeypatch.setattr(anim, "render_frames", failing)
    with pytest.raises(RuntimeError, match="planted"):
        animate(short_run, tmp_path / "x.gif", fps=5, speed=6.0, dpi=40, progress=None)
    assert list(tmp_path.iterdir()) == []
