"""What a run leaves: the Result, its run folder, the metrics, the verdicts and the replay
of the agents' maps."""
