"""The Rerun recording of a run: what is recorded, the writer process, the viewers, and reading a recording back."""
