"""The `mitsuba` backend: the methods of docs/spec.md in Dr.Jit on Mitsuba 3 scenes (README.md)."""
