"""A run of the splitting scheme (Section 5): the step loop, its records, and the outcome measures of Section 7."""
