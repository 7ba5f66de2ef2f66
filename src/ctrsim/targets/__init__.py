"""Target motions: how p_g moves (SPEC R26), one module each, a slot of
ctrsim.registry.TARGETS; the step's first stage calls its `move_target` kernel."""
