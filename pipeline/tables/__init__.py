"""Tables of runs: atomic reading and writing, the per-step metric declarations, aggregation of runs and comparison against a reference."""
