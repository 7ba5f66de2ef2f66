"""The names the scenario schema accepts for the step's slots (numba-free, for the reader).

A formation law's index in LAWS is its id in state.Params.law and in the dispatch of
control.laws; a vehicle model's index in MODELS is its id in Params.model and in the
dispatch of ctrsim.vehicles (SPEC R16, R19).
"""

LAWS = ("paper", "phase-lock")  # formation.law: SPEC sections 4-5, R20
MODELS = ("point", "fixed-wing")  # vehicle.model: SPEC R16, the paper's (1) and a turn limit
