"""The talk's table beside this run's numbers (pipeline.analysis.talk_table), per backend, at
the default 2 rays/pixel schedule. Present only when the run rendered the methods it needs on
petit_coin and on a leak scene (vpl_room, colour_leak)."""

from __future__ import annotations

from pipeline.analysis import talk_table as st

from ..context import DEFAULT_PARAMS
from .overview import summary_rows


def build(ctx) -> dict:
    rows = summary_rows(ctx)
    if rows.empty:
        return {"tables": []}
    rows = rows[rows.params == DEFAULT_PARAMS]
    res = (ctx.run.get("spec") or {}).get("resolution")
    tables = []
    for backend, g in rows.groupby("backend"):
        if not st.needed(set(zip(g.scene, g.method))):
            continue
        setting = f"{backend}, {res[0]}x{res[1]}" if res else backend
        tables.append(
            {
                "backend": backend,
                "setting": setting,
                "talk_setting": st.TALK_SETTING,
                "rows": [
                    {"row": r["row"], "talk": st.fmt(r["talk"], r["kind"]), "ours": st.fmt(r["ours"], r["kind"])}
                    for r in st.talk_table(g)
                ],
            }
        )
    return {"tables": tables}
