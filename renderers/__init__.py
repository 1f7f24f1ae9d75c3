"""Renderer plugins (entry-point group `visreuse.renderers`) and the interface they implement."""
