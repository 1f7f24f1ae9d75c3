"""Image metrics of docs/spec.md "Metrics", one module per family. All take linear Rec.709
float arrays (H, W, 3) and a reference of the same frame; none of them reads files except
`images` (EXR in) and `timing` (render.json in)."""
