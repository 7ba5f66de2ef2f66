"""Communication between agents (SPEC R29): the [comms] table, the radio's messages,
beliefs, claimed ranks and conflicts, and the link's metrics."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import ctrsim
from ctrsim.control.phases import PHASE_FORMATION
from ctrsim.engine.state import build
from ctrsim.errors import ScenarioError
from ctrsim.links import radio
from ctrsim.links.comms import loss_chain, slots
from ctrsim.planning import PlanMemo, planner_for
from ctrsim.scenario import loads_scenario, with_overrides
from texts import BASE_TOML

PERFECT = {"comms.loss": 0.0, "comms.latency": 0.0, "comms.rate": 10.0}  # dt = 0.1 s

# two agents 40 m apart, beyond each other's r_d (10 m), clear of BASE_TOML's obstacle
PAIR = {"agents.starts": [[20.0, 20.0], [20.0, 60.0]], "sim.t_max": 10000.0}


def _pair(**comms: float):
    """The PAIR scenario with these [comms] keys (loss 0 when none is given: the radio
    is modelled), and its run state at t = 0."""
    keys = {f"comms.{k}": v for k, v in (comms or {"loss": 0.0}).items()}
    s = with_overrides(loads_scenario(BASE_TOML, "pair"), PAIR | keys)
    return s, build(s, PlanMemo(planner_for(s), s.world.shape).memo)


def _hear(st, k: int, p: np.ndarray) -> None:
    """The link stage of step k at the true positions p (n, 2), as the step calls it."""
    radio.hear(k, p, st.params, st.team, st.link, st.trajectory)


def _outcomes(loss: float, burst: float, steps: int) -> np.ndarray:
    """Whether each of agent 1's messages to agent 0 was lost, over `steps` steps."""
    s, st = _pair(loss=loss, burst=burst)
    p = np.array(s.start_positions)
    lost = np.empty(steps, bool)
    for k in range(steps):
        _hear(st, k, p)
        lost[k] = st.link.chain[0, 1] == 1
    return lost


@pytest.mark.parametrize("name", ["paper-fig1", "phase-lock-fig1", "target-orbit"])
def test_a_perfect_link_written_out_changes_nothing(name: str) -> None:
    """Loss 0, latency 0, unlimited range and one broadcast a step: the same trajectory,
    ranks and events as no [comms] table (SPEC R29), with every message delivered."""
    s = ctrsim.load_scenario(name)
    if s.sim.t_max > 400:
        s = with_overrides(s, {"sim.t_max": 400.0})
    plain = ctrsim.simulate(s)
    heard = ctrsim.simulate(with_overrides(s, PERFECT | {"comms.rate": 1.0 / s.sim.dt}))
    assert heard.scenario.link_slot is radio
    assert np.array_equal(plain.positions, heard.positions)
    assert np.array_equal(plain.rank, heard.rank)
    assert plain.events == heard.events
    m = heard.metrics()
    assert m["delivery_ratio"] == 1.0 and m["rank_conflicts"] == 0
    assert m["message_age_max"] in (None, 0.0)
    assert plain.metrics()["delivery_ratio"] is None


def test_no_comms_table_is_the_perfect_link() -> None:
    s = ctrsim.load_scenario("paper-fig1")
    assert s.link_slot.NAME == "perfect" and not s.has("hears")
    assert "[comms]" not in s.to_toml()
    lossy = with_overrides(s, {"comms.loss": 0.2})
    assert lossy.has("hears")
    assert loads_scenario(lossy.to_toml(), "back").comms == lossy.comms


def test_a_lossy_delayed_run_is_reproducible_however_it_is_stepped() -> None:
    """Draws come from sim.seed by a counter hash: the same run in one call and in
    chunks of a Simulation, bit for bit; another seed, another run."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"),
                       {"sim.t_max": 150.0, "comms.loss": 0.5, "comms.burst": 3.0,
                        "comms.latency": 0.4, "comms.jitter": 0.5})  # fmt: skip
    whole = ctrsim.simulate(s)
    sim = ctrsim.Simulation(s)
    for until in (3.7, 50.1, 77.7):
        sim.run(until=until)
        for _ in range(13):
            sim.step()
    sim.run()
    chunked = sim.result()
    assert np.array_equal(whole.positions, chunked.positions)
    assert whole.events == chunked.events
    for name in ("belief", "message_age", "heard"):
        assert np.array_equal(getattr(whole, name), getattr(chunked, name), equal_nan=True)
    assert whole.metrics()["delivery_ratio"] == chunked.metrics()["delivery_ratio"]
    other = ctrsim.simulate(with_overrides(s, {"sim.seed": s.sim.seed + 1}))
    assert other.metrics()["delivery_ratio"] != whole.metrics()["delivery_ratio"]


@pytest.mark.parametrize(
    ("loss", "burst", "fresh", "stay"),
    [(0.2, 1.0, 0.2, 0.2), (0.5, 1.0, 0.5, 0.5), (0.2, 4.0, 0.05, 0.8), (0.5, 4.0, 0.125, 0.875)],
)
def test_losses_and_their_bursts_have_the_stated_statistics(
    loss: float, burst: float, fresh: float, stay: float
) -> None:
    """The stationary loss is `loss` and a burst lasts burst / (1 - loss) messages on
    average (ctrsim.links.comms.loss_chain: P(lost | delivered) and P(lost | lost) worked
    out by hand here), within 5 standard errors of 40,000 draws."""
    lost = _outcomes(loss, burst, 40_000)
    assert loss_chain(_pair(loss=loss, burst=burst)[0]) == pytest.approx((fresh, stay))
    # a burst's length is geometric with mean 1 / (1 - stay); losses are correlated over
    # about that many messages, so the standard error grows by sqrt(2 mean - 1)
    mean = burst / (1.0 - loss)
    spread = math.sqrt(loss * (1 - loss) * (2 * mean - 1) / lost.size)
    assert abs(lost.mean() - loss) < 5 * spread
    edges = np.diff(np.concatenate([[0], lost.astype(np.int8), [0]]))
    lengths = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)  # each burst's
    sd = math.sqrt(stay) / (1.0 - stay)  # of a geometric length with P(go on) = stay
    assert abs(lengths.mean() - mean) < 5 * sd / math.sqrt(lengths.size)


@pytest.mark.parametrize(("latency", "steps"), [(0.5, 5), (0.25, 3), (0.3, 3), (0.0, 0)])
def test_a_message_arrives_ceil_latency_over_dt_steps_after_it_is_sent(
    latency: float, steps: int
) -> None:
    s, st = _pair(latency=latency)
    p = np.array(s.start_positions)
    for k in range(20):
        _hear(st, k, p)
        stamp = st.link.belief[0, 1, radio.STAMP]
        assert stamp == (k - steps if k >= steps else -1)


def test_jitter_delivers_out_of_order_and_the_newest_is_kept() -> None:
    s, st = _pair(jitter=2.0)
    assert slots(s) == 21
    p = np.array(s.start_positions)
    stamps = []
    for k in range(400):
        _hear(st, k, p)
        stamps.append(st.link.belief[0, 1, radio.STAMP])
    kept = np.array(stamps)
    assert np.all(np.diff(kept) >= 0)  # the newest by stamp is kept
    assert np.all((np.arange(400) - kept)[kept >= 0] <= 20)  # within latency + jitter
    assert len(set(np.diff(kept[kept >= 0]).tolist())) > 2  # the delays vary


def test_beyond_range_nothing_is_sent_and_nothing_is_known() -> None:
    s, st = _pair(range=39.0)  # the agents are 40 m apart
    p = np.array(s.start_positions)
    for k in range(10):
        _hear(st, k, p)
    assert st.link.counts[0] == 0 and st.link.belief[0, 1, radio.STAMP] == -1
    assert np.isnan(st.team.views[0, 1]).all()  # no belief: the law ignores it
    assert np.array_equal(st.team.views[0, 0], p[0])
    p2 = p.copy()
    p2[1, 1] = 58.0  # 38 m apart: in range
    _hear(st, 10, p2)
    assert st.link.counts[0] == 2 and st.link.belief[0, 1, radio.STAMP] == 10
    assert np.array_equal(st.team.views[0, 1], p2[1])


def test_a_belief_is_propagated_to_now() -> None:
    """A sender moving straight is moved by its velocity times the message's age; one in
    phase 2 on C(p_g, L_g) is rotated about p_g at vbar / L_g (SPEC R29)."""
    s, st = _pair(latency=1.0)
    p = np.array(s.start_positions)
    for k in range(12):  # agent 1 flies +x at 1 m/s from step 0
        _hear(st, k, p)
        p = p + np.array([[0.0, 0.0], [0.1, 0.0]])
    view = st.team.views[0, 1]  # at step 11, heard from step 1: x = 20.1, v = 1 m/s
    assert view == pytest.approx([20.1 + 1.0, 60.0], abs=1e-9)
    g, radius = np.array(s.target.position), s.formation.radius
    st.team.phase[1] = PHASE_FORMATION
    for k in range(12, 30):
        angle = (k - 12) * 0.1 * s.agents.speed / radius
        p[1] = g + radius * np.array([math.cos(angle), math.sin(angle)])
        _hear(st, k, p)
    # heard from step 19, one second old: turned on by vbar / L_g for 1 s, as at step 29
    turned = 17 * 0.1 * s.agents.speed / radius
    expected = g + radius * np.array([math.cos(turned), math.sin(turned)])
    assert st.team.views[0, 1] == pytest.approx(expected, abs=1e-9)


def _enter(st, k: int, agent: int) -> None:
    """Agent `agent` enters B(p_g, D) at step k, as the step's phase switch leaves it."""
    st.team.phase[agent] = PHASE_FORMATION
    st.team.in_transit[agent] = False
    st.link.entered[agent] = k


def test_ranks_are_claimed_in_the_order_of_entry_heard() -> None:
    s, st = _pair()
    p = np.array(s.start_positions)
    _enter(st, 3, 1)
    _hear(st, 3, p)
    assert st.team.rank.tolist() == [0, 1] and st.link.news[1, 0] == 1
    _enter(st, 5, 0)
    _hear(st, 5, p)
    assert st.team.rank.tolist() == [2, 1] and st.link.news[0, 0] == 2
    assert (st.link.news[:, 1] == -1).all()  # no conflict
    assert st.link.order[0].tolist() == [1, 0] and st.link.rank_views[0].tolist() == [2, 1]


def test_a_rank_conflict_is_resolved_by_the_later_entry() -> None:
    """Out of range both claim rank 1; once one hears the other, the later entry takes
    the lowest rank it believes free (SPEC R29), and a follower that believes in no
    leader flies as one."""
    s, st = _pair(range=30.0)
    p = np.array(s.start_positions)  # 40 m apart
    _enter(st, 2, 0)
    _enter(st, 4, 1)
    _hear(st, 4, p)
    assert st.team.rank.tolist() == [1, 1]
    p[1, 1] = 45.0  # in range
    _hear(st, 5, p)
    assert st.team.rank.tolist() == [1, 2]
    assert st.link.news[1].tolist() == [0, 0, 1, 2]  # heard 0 holding 1: 1 -> 2
    assert st.link.news[0, 1] == -1  # the earlier entry keeps its rank
    assert st.link.rank_views[1].tolist() == [1, 2]
    p[1, 1] = 60.0
    _, st2 = _pair(range=30.0)
    _enter(st2, 2, 0)
    _hear(st2, 2, p)
    st2.team.rank[1] = 2  # a follower out of range, with no belief of a leader
    st2.team.phase[1] = PHASE_FORMATION
    _hear(st2, 3, p)
    assert st2.link.rank_views[1, 1] == 1  # it flies (10)-(14) until it hears one


def test_a_run_beyond_range_logs_conflicts_and_ends_with_unique_ranks() -> None:
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"comms.range": 20.0})
    result = ctrsim.simulate(s)
    conflicts = result.events_of("rank_conflict")
    changes = result.events_of("rank_change")
    assert conflicts and len(changes) == len(conflicts)
    for c, ch in zip(conflicts, changes, strict=True):
        held = ch.detail["previous_rank"]
        assert (c.time, c.agent, c.detail["rank"]) == (ch.time, ch.agent, held)
    m = result.metrics()
    assert m["rank_conflicts"] == len(conflicts)
    assert sorted(m["ranks"]) == [1, 2, 3] and m["formation_reached"]


def test_a_lossy_run_reports_its_delivery_and_ages() -> None:
    """With independent losses the newest message is latency + G dt old, G the losses
    since it (geometric: mean loss / (1 - loss) steps): 0.6 s at loss 0.5, latency 0.5."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"),
                       {"comms.loss": 0.5, "comms.latency": 0.5})  # fmt: skip
    m = ctrsim.simulate(s).metrics()
    assert 0.45 < m["delivery_ratio"] < 0.55
    assert m["message_age_mean"] == pytest.approx(0.5 + 0.1 * 0.5 / 0.5, rel=0.05)
    assert m["message_age_max"] > m["message_age_mean"]


@pytest.mark.parametrize(
    ("key", "value", "bound"),
    [("range", -1.0, "> 0"), ("range", 1e400, "finite"), ("loss", 1.0, "[0, 1)"),
     ("loss", math.nan, "finite"), ("burst", 0.5, ">= 1"), ("latency", -0.1, "[0, sim.t_max"),
     ("jitter", 1e9, "[0, sim.t_max"), ("rate", 100.0, "1 / sim.dt] = [0.0001, 10] Hz")],
)  # fmt: skip
def test_bad_comms_keys_are_named_with_their_bounds(key: str, value: float, bound: str) -> None:
    with pytest.raises(ScenarioError) as err:
        _pair(**{key: value})
    assert f"comms.{key} = " in str(err.value) and bound in str(err.value)


def test_a_latency_that_would_not_fit_in_memory_is_refused() -> None:
    s = with_overrides(loads_scenario(BASE_TOML, "pair"), PAIR)
    with pytest.raises(ScenarioError, match=r"messages in flight .* at most 1 GiB"):
        with_overrides(s, {"sim.t_max": 1e9, "sim.dt": 0.001, "comms.latency": 1e7})


def test_the_beliefs_are_recorded_and_read_back(tmp_path) -> None:
    """belief, message_age and heard (ctrsim.results.trajectory) of a lossy run: the
    ages and deliveries agree with the metrics, a run folder gives them back, and a run
    kept every 10th step keeps their rows of those steps."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"),
                       {"sim.t_max": 300.0, "comms.loss": 0.5, "comms.latency": 1.0})  # fmt: skip
    r = ctrsim.simulate(s)
    n = s.n_agents
    assert r.belief.shape == (len(r.t), n, 2) and r.heard.shape == (len(r.t), n, n)
    m = r.metrics()
    assert np.nanmax(r.message_age) == pytest.approx(m["message_age_max"])
    assert np.nanmean(r.message_age) == pytest.approx(m["message_age_mean"])
    off = ~np.eye(n, dtype=bool)  # every step each agent sends to the n - 1 others
    assert r.heard[:, off].sum() / (len(r.t) * n * (n - 1)) == m["delivery_ratio"]
    leader = int(np.flatnonzero(r.rank == 1)[0])
    led = r.phase[:, leader] == PHASE_FORMATION  # the leader believes itself the leader
    assert led.any() and np.isnan(r.belief[led, leader]).all()
    for f in set(range(n)) - {leader}:  # a follower in phase 2 knows where the leader is
        both = led & (r.phase[:, f] == PHASE_FORMATION)
        off_by = np.linalg.norm(r.belief[both, f] - r.positions[both, leader, :2], axis=1)
        assert both.any() and np.nanmedian(off_by) < 0.1  # propagated along the circle
    back = ctrsim.Result.load(r.save(tmp_path / "run"))
    for name in ("belief", "message_age", "heard"):
        assert np.array_equal(getattr(back, name), getattr(r, name), equal_nan=True)
    sparse = ctrsim.simulate(with_overrides(s, {"sim.record_every": 10}))
    assert np.array_equal(sparse.belief, r.belief[::10], equal_nan=True)
    plain = ctrsim.simulate(with_overrides(s, {"comms": {}}))
    assert plain.belief is None and plain.heard is None


def test_figures_show_the_beliefs_and_the_message_ages() -> None:
    """The message-age series exists with a [comms] table only; the animation's frame
    draws each follower's belief of the leader where the run recorded it."""
    from ctrsim.viz.animate import _Frames
    from ctrsim.viz.series import kinds_of, series_figure

    s = with_overrides(ctrsim.load_scenario("paper-fig1"),
                       {"sim.t_max": 400.0, "comms.loss": 0.5, "comms.latency": 1.0})  # fmt: skip
    r = ctrsim.simulate(s)
    assert "message-age" in kinds_of(r)
    assert "message-age" not in kinds_of(ctrsim.simulate(with_overrides(s, {"comms": {}})))
    fig = series_figure(r, "message-age")
    drawn = np.concatenate([line.get_ydata() for line in fig.axes[0].lines[: s.n_agents]])
    assert np.nanmin(drawn) >= 1.0 and np.nanmax(drawn) <= np.nanmax(r.message_age)  # sampled
    frames = _Frames(r, dpi=40)
    frames.draw(float(r.t[-1]))
    k = len(r.t) - 1
    for i, mark in enumerate(frames.beliefs.marks):
        x, _ = mark.get_data()
        assert (len(x) == 1) == bool(np.isfinite(r.belief[k, i, 0]))
        if len(x):
            assert x[0] == r.belief[k, i, 0]
    assert len(frames.beliefs.links.get_segments()) == int(r.heard[k].sum())


def test_the_comms_study_pairs_its_draws_and_varies_the_link() -> None:
    """The built-in comms-study: 160 points; a run's link seed comes from its own draw,
    the same for a repetition at every point (a paired comparison); the grid's whole
    [comms] table (the range) and its keys combine, and the grid is left as it was."""
    from ctrsim.sweep.spec import build_scenario, load_sweep, run_seed

    sweep = load_sweep("comms-study")
    assert len(sweep.points) == 160 and sweep.total == 1600
    a, b = sweep.points[0], sweep.points[-1]
    sa = build_scenario(sweep, a, np.random.default_rng(run_seed(sweep, 0, 2)))
    sb = build_scenario(sweep, b, np.random.default_rng(run_seed(sweep, 159, 2)))
    assert sa.sim.seed == sb.sim.seed and sa.agents.starts == sb.agents.starts
    assert sa.comms.range is None and sb.comms.range == 20.0
    assert (sb.comms.loss, sb.comms.latency, sb.comms.burst) == (0.9, 2.0, 5.0)
    assert b["comms"] == {"range": 20.0}  # with_overrides copies a whole table it is given


def test_a_broadcast_rate_spaces_each_agents_messages() -> None:
    """rate 2 Hz at dt 0.1 s: a broadcast every 5 steps, agent i at offset i (SPEC R29)."""
    s, st = _pair(rate=2.0)
    p = np.array(s.start_positions)
    stamps: dict[int, set] = {0: set(), 1: set()}
    for k in range(50):
        _hear(st, k, p)
        stamps[0].add(float(st.link.belief[1, 0, radio.STAMP]))
        stamps[1].add(float(st.link.belief[0, 1, radio.STAMP]))
    assert stamps[0] == set(map(float, range(0, 50, 5)))
    assert stamps[1] == {-1.0, *map(float, range(1, 50, 5))}  # nothing heard at step 0
    assert st.link.counts[0] == 20  # 10 broadcasts each, one copy each


@pytest.mark.parametrize("wind", [(0.0, 0.0), (0.3, 0.0)])
def test_a_belief_follows_the_time_phase_under_time_spacing(wind) -> None:
    """Under time spacing (SPEC R28) a circling sender is propagated along its time phase:
    in still air that is the uniform rotation at vbar / L_g; in wind, a belief one period
    old is back where it was heard."""
    from ctrsim.control.time_phase import fill_table

    s = with_overrides(loads_scenario(BASE_TOML, "pair"), PAIR | {
        "comms.latency": 0.0, "formation.law": "phase-lock", "formation.spacing": "time",
        "wind.velocity": list(wind)})  # fmt: skip
    st = build(s, PlanMemo(planner_for(s), s.world.shape).memo)
    period = fill_table(*wind, s.agents.speed, s.formation.radius, st.team.phase_table)
    st.team.table_wind[:] = (*wind, period)
    g, radius = np.array(s.target.position), s.formation.radius
    heard = g + radius * np.array([math.cos(0.3), math.sin(0.3)])
    st.team.phase[1] = PHASE_FORMATION
    _hear(st, 0, np.array([s.start_positions[0], heard]))
    far = np.array([s.start_positions[0], [0.0, 99.0]])  # beyond r_d: heard only
    for age in (7.0, period):
        k = round(age / s.sim.dt)
        radio._views(k, far, st.params, st.team.rank, st.team.target, st.team.phase_table,
                     st.team.table_wind, st.team.views, st.link.belief, st.link.rank_views,
                     st.link.order, st.link.age, st.link.counts, np.zeros((2, 2)))  # fmt: skip
        angle = 0.3 + k * s.sim.dt * s.agents.speed / radius
        if wind == (0.0, 0.0):
            expected = g + radius * np.array([math.cos(angle), math.sin(angle)])
            assert st.team.views[0, 1] == pytest.approx(expected, abs=1e-3)
        elif age == period:
            assert st.team.views[0, 1] == pytest.approx(heard, abs=0.05)
        else:  # seven seconds on in wind: not where a uniform rotation would put it
            uniform = g + radius * np.array([math.cos(angle), math.sin(angle)])
            assert np.linalg.norm(st.team.views[0, 1] - uniform) > 0.05


def test_a_range_within_the_circles_width_warns() -> None:
    """comms.range at most 2 (L_g + eps_g): opposite agents on the circle may never hear
    each other (the comms-study's two leaders); a wider range does not warn."""
    s = ctrsim.load_scenario("paper-fig1")  # L_g = 10 m, eps_g = 1 m
    with pytest.warns(ctrsim.ScenarioWarning, match=r"comms.range = 22 m is not above 2 \("):
        with_overrides(s, {"comms.range": 22.0})
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*comms.range", category=ctrsim.ScenarioWarning)
        with_overrides(s, {"comms.range": 22.5})
