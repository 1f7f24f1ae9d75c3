"""colour-science, imported once with its optional-dependency warnings (no SciPy here) silenced."""

import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import colour  # noqa: F401

    colour.utilities.filter_warnings(colour_usage_warnings=True)
