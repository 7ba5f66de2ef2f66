"""The [comms] table (SPEC R29): the agents' radio link, its bounds and derived values.

An absent or empty table is the paper's tacit perfect link (every agent knows every
other's state at once, at any range); any key given models the radio
(ctrsim.links.radio), so a perfect link can also be written out (loss 0, latency 0,
unlimited range, rate 1 / dt) and gives the same results.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

from ..errors import ScenarioWarning
from ..values import fmt_value, param

if TYPE_CHECKING:
    from ..scenario import Scenario

MESSAGE = 13  # float64 fields of a message in flight (ctrsim.links.radio)
MAX_INBOX = 1 << 30  # bytes: the messages in flight a run may hold
ROUNDING = 1e-9  # steps: a delay of latency / dt within this of a whole step is that step


@dataclass(frozen=True)
class Comms:
    """The agents' link (SPEC R29): its range, losses (independent or in bursts), delay and
    broadcast rate; every key None (the default) is the paper's perfect link."""

    range: float | None = field(default=None, metadata=param(
        "float", "m", "a message reaches the agents within this distance of its sender when "
        "it is sent; default unlimited"))  # fmt: skip
    loss: float | None = field(default=None, metadata=param(
        "float", "", "probability that a message is lost, in [0, 1); default 0"))  # fmt: skip
    burst: float | None = field(default=None, metadata=param(
        "float", "", "how much longer loss bursts are than independent losses' (mean burst "
        "1 / (1 - loss) messages), >= 1: a Gilbert chain whose stationary loss is `loss`; "
        "default 1, independent losses"))  # fmt: skip
    latency: float | None = field(default=None, metadata=param(
        "float", "s", "a message arrives ceil(latency / dt) steps after it is sent; default "
        "0, in the step it is sent"))  # fmt: skip
    jitter: float | None = field(default=None, metadata=param(
        "float", "s", "an extra delay drawn uniformly in [0, jitter] for each message (so "
        "messages can arrive out of order); default 0"))  # fmt: skip
    rate: float | None = field(default=None, metadata=param(
        "float", "Hz", "each agent broadcasts every round(1 / (rate dt)) steps, agent i at "
        "offset i; default 1 / dt, every step"))  # fmt: skip


def hears(s: Scenario) -> bool:
    """Does the scenario model the radio (any [comms] key given, SPEC R29)?"""
    return any(getattr(s.comms, f.name) is not None for f in fields(Comms))


def loss_chain(s: Scenario) -> tuple[float, float]:
    """The loss chain's probabilities (P(lost | the last message delivered), P(lost | the
    last lost)): loss / burst and 1 - (1 - loss) / burst. Its stationary loss is `loss`
    and its mean burst burst / (1 - loss) messages; burst 1 gives (loss, loss), independent
    losses. A pair's first message is lost with probability `loss`."""
    loss = s.comms.loss or 0.0
    burst = s.comms.burst or 1.0
    return loss / burst, 1.0 - (1.0 - loss) / burst


def period(s: Scenario) -> int:
    """Steps between an agent's broadcasts: round(1 / (rate dt)), at least 1."""
    rate = s.comms.rate
    return 1 if rate is None else max(1, round(1.0 / (rate * s.sim.dt)))


def delay_steps(latency: float, dt: float) -> int:
    """ceil(latency / dt) (steps), a quotient within ROUNDING of a whole number taken as
    it: a message's delay, for the messages in flight and (compiled by
    ctrsim.links.radio) in the radio's kernel."""
    return max(0, math.ceil(latency / dt - ROUNDING))


def most_delay(s: Scenario) -> int:
    """The longest delay a message can have (steps): that of latency + jitter."""
    c = s.comms
    return delay_steps((c.latency or 0.0) + (c.jitter or 0.0), s.sim.dt)


def slots(s: Scenario) -> int:
    """Messages in flight at once from one agent to another: most_delay // period + 1."""
    return most_delay(s) // period(s) + 1


def check_comms(s: Scenario) -> list[str]:
    """The [comms] keys' bounds (SPEC R29), as problem texts."""
    c, p = s.comms, []
    if c.range is not None and not (math.isfinite(c.range) and c.range > 0):
        p.append(f"comms.range = {fmt_value(c.range)} must be > 0 and finite m (leave it out "
                 "for an unlimited range)")  # fmt: skip
    if c.loss is not None and not 0.0 <= c.loss < 1.0:
        p.append(f"comms.loss = {fmt_value(c.loss)} must lie in [0, 1) (a probability per "
                 "message; 1 would be no link)")  # fmt: skip
    if c.burst is not None and not (math.isfinite(c.burst) and c.burst >= 1.0):
        p.append(f"comms.burst = {fmt_value(c.burst)} must be >= 1 and finite (1: independent "
                 "losses)")  # fmt: skip
    t_max = s.sim.t_max
    for key in ("latency", "jitter"):
        value = getattr(c, key)
        if value is not None and not 0.0 <= value <= t_max:
            p.append(f"comms.{key} = {fmt_value(value)} must lie in [0, sim.t_max = "
                     f"{fmt_value(t_max)}] s")  # fmt: skip
    if c.rate is not None and s.sim.dt > 0 and t_max > 0:
        top = 1.0 / s.sim.dt
        if not (math.isfinite(c.rate) and 1.0 / t_max <= c.rate <= top * (1.0 + ROUNDING)):
            p.append(f"comms.rate = {fmt_value(c.rate)} must lie in [1 / sim.t_max, 1 / "
                     f"sim.dt] = [{1.0 / t_max:.4g}, {top:.4g}] Hz (at most one broadcast a "
                     "step)")  # fmt: skip
    if s.sim.dt > 0 and t_max > 0 and not p:  # the messages in flight, n^2 of each slot
        size = s.n_agents**2 * slots(s) * MESSAGE * 8
        if size > MAX_INBOX:
            delay = (c.latency or 0.0) + (c.jitter or 0.0)
            p.append(f"comms.latency + comms.jitter = {fmt_value(delay)} s keeps {slots(s)} "
                     f"messages in flight per pair of the "
                     f"{s.n_agents} agents, {size / 2**30:.3g} GiB; at most "
                     f"{MAX_INBOX / 2**30:g} GiB (a lower latency or rate)")  # fmt: skip
    return p


def warn_comms(s: Scenario) -> None:
    """Warn where two agents on opposite sides of the formation circle can be out of each
    other's range: comms.range at most 2 (L_g + eps_g). Ranks are claimed from what each
    agent hears directly (SPEC R29), so two that entered unheard by each other can hold
    one rank for good, and R12's avoidance, which rests on the ranks, then fails between
    them (measured in the comms-study: docs/studies/comms.md)."""
    c, f = s.comms, s.formation
    across = 2.0 * (f.radius + f.eps_g)
    if c.range is not None and c.range <= across:
        warnings.warn(
            f"{s.name}: comms.range = {fmt_value(c.range)} m is not above 2 (L_g + eps_g) = "
            f"{across:g} m: agents on opposite sides of C(p_g, L_g) may never hear each "
            "other, and two may hold one rank for good (SPEC R29)",
            ScenarioWarning,
            stacklevel=4,
        )
