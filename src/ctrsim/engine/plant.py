"""The plant stage of the step (SPEC R15 (4)): every agent's vehicle model turns its
command into motion, by the run's vehicle.model (a module of ctrsim.registry.VEHICLES)."""

from __future__ import annotations

from ..registry import VEHICLES, dispatch

# move(params.model, p, command, params, psi, omega, blow, nxt, heading_row, turn_row,
# forced, frame): the positions after dt into nxt (n, dim) from the positions p (n, dim)
# and the commands (n, dim, m/s), with the headings psi and turn rates omega (n,) of
# state.Craft, this step's gusts blow (n, 2, m/s), the trajectory's heading and turn-rate
# rows (n,) of the step, the callers' turn-rate commands forced (n, rad/s, nan for none)
# the wind each agent's heading corrects for, frame (n, 2, m/s: R17, R26), and the laws'
# feed-forward turn rates feed (n, rad/s: R25)
move = dispatch(
    [m.move for m in VEHICLES],
    ("p", "command", "params", "psi", "omega", "blow", "nxt", "heading_row", "turn_row",
     "forced", "frame", "feed"),
    "vehicle model",
)  # fmt: skip
