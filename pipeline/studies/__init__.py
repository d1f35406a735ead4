"""Studies over many runs: accuracy against cost, the phase maps and their batch runner, the pictures and the CI reference suite."""
