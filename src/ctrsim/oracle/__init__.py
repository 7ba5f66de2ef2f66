"""The reference engine: SPEC R1-R15 in plain Python, the test oracle of the compiled
engine (never a second production path)."""
