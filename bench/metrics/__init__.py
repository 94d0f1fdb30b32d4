"""Measurements of a run, as pure functions of its time series (numpy arrays, SI units)."""
