"""Batch evaluation: a TOML spec -> content-addressed jobs -> renders -> metrics in the store."""
