"""What the pipeline and the renderers share, and the only package both import: the scene IR
(ir.py), its interchange (interchange.py), the per-frame tables every backend samples
(emitters.py, emitter_shaping.py, environment.py), the method table and its parameters
(method_table.json/.py, params.py), the render output's EXR layout (exr.py), provenance and
the optional extras. It imports nothing of pipeline/ or renderers/; renderers/ import nothing of
pipeline/ (no USD here: jobs carry their interchange)."""
