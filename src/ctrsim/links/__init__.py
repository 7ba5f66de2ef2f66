"""Communication links: what each agent has heard of the others (SPEC R29), one module
each, a slot of ctrsim.registry.LINKS; the step's link stage calls its `hear` kernel."""
