"""The `mitsuba` backend: the methods of METHODS.md in Dr.Jit on Mitsuba 3 scenes (README.md)."""
