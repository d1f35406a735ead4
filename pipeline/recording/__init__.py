"""The Rerun recording of a run: what is recorded and how it is laid out, the viewers, opening a run, and reading a recording back."""
