"""The talk's table beside this run's numbers (pipeline.analysis.talk_table interval_table), per
backend, at the default 2 rays/pixel schedule: each figure the mean over seeds with its 95% t
interval, ratios taken seed by seed, the time ratio the median of the seeds' ratios of jobs
rendered back to back (pipeline/analysis/time_ratios.py), the plain RMSPE ratio first and the
one without the top 0.01% of pixels beside it. Present only when the run rendered the methods it
needs on petit_coin and on a leak scene (vpl_room, colour_leak)."""

from __future__ import annotations

from core.exr import read_exr
from pipeline.analysis import talk_table as st
from renderers.base import RenderResult

from ..context import DEFAULT_PARAMS


def _noise(refs) -> dict[str, tuple[float, float]]:
    """scene -> talk_table.reference_noise of its reference's last frame (what RMSPE is scored
    against); a reference whose files cannot be read gives no noise row's correction."""
    out = {}
    for ref in refs.itertuples():
        try:
            frame = read_exr(RenderResult.load(ref.out).frames[-1])
        except (OSError, ValueError, IndexError, KeyError):
            continue
        if frame.var is not None:
            out[ref.scene] = st.reference_noise(frame.rgb, frame.var)
    return out


def build(ctx) -> dict:
    w = ctx.wide
    if w.empty or "params" not in w:
        return {"tables": []}
    w = w[(w.status == "ok") & (w.params == DEFAULT_PARAMS)]
    res = (ctx.run.get("spec") or {}).get("resolution")
    tables = []
    for backend, g in w.groupby("backend"):
        if not st.needed(set(zip(g.scene, g.method))):
            continue
        setting = f"{backend}, {res[0]}x{res[1]}" if res else backend
        rows = st.interval_table(g[g.method != "reference"], _noise(g[g.method == "reference"]))
        tables.append(
            {
                "backend": backend,
                "setting": setting,
                "talk_setting": st.TALK_SETTING,
                "rows": [
                    {
                        "row": r["row"],
                        "talk": st.fmt(r["talk"], r["kind"]),
                        "ours": st.fmt_interval(r["ours"], r["kind"]),
                    }
                    for r in rows
                ],
            }
        )
    return {"tables": tables}
