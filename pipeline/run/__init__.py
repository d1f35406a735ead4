"""One run of an experiment: the run loop and its sinks, signals and exit codes, the summary row and the error estimate."""
