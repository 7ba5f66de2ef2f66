"""The step's first stages (SPEC R15 (0)): the target moves (SPEC R26) and each agent
hears the others (R29), by the run's target motion and link (modules of
ctrsim.registry.TARGETS and LINKS), through dispatches generated from the registry."""

from __future__ import annotations

from ..registry import LINKS, TARGETS, dispatch

# move_target(params.target_motion, k, params, target): p_g at step k into target (2,), m
move_target = dispatch([m.move_target for m in TARGETS], ("k", "params", "target"),
                       "target motion")  # fmt: skip

# hear(params.link, k, p, params, views): what each agent knows of the others at step k,
# from the positions p (n, dim, m), into views (n, n, dim, m) where the link is not perfect
hear = dispatch([m.hear for m in LINKS], ("k", "p", "params", "views"), "link")
