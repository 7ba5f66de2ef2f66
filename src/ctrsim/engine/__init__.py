"""The engine: the run state, the one compiled step (SPEC R15), the run loop and
`Simulation`, each agent's map, perception, noise, events, recording, deadlock detection
and the compile warm-up."""
