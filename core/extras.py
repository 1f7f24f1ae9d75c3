"""The optional parts of visreuse and the pip extra that installs each (pyproject.toml's
[project.optional-dependencies]), so a missing one says how to get it."""

from __future__ import annotations

import importlib.util

# import name -> extra
EXTRAS = {
    "mitsuba": "mitsuba",
    "drjit": "mitsuba",
    "distributed": "dask",
    "dask": "dask",
    "pyvista": "preview",
    "oidn": "denoise",
}


def not_installed(module: str) -> str:
    return f"{module} not installed: pip install visreuse[{EXTRAS[module]}]"


def missing(module: str) -> str | None:
    """None when `module` can be imported, else the sentence saying which extra installs it."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a None in sys.modules, a broken parent package
        found = False
    return None if found else not_installed(module)
