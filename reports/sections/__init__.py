"""One module per report section; each has build(ctx) -> dict for its template."""
