"""The regular operator (41): the growth field Psi (PSD)/(PSD2) and the time-stepping schemes."""
