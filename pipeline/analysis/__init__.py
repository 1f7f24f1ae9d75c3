"""Analyses of scored runs: pure functions on pandas DataFrames (no store, no files)."""
