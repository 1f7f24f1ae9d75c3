"""Benchmark (not a test): the seed's table reproduced in ratio on the Embree backend.

petit_coin (shadow noise) with wyman2021 vs tokuyoshi2024 at the default 2 rays/pixel schedule,
and vpl_room (the seed's kind: colour leak in VPL light) and colour_leak (coloured lights, direct)
with bitterli2020 vs tokuyoshi2024+bitterli2020, against a high-spp reference,
run as an ordinary batch (pipeline.batch) so the run's report shows the same table (section
"seed table", reports/sections/seed_table.py). Prints the markdown table and writes it into
bench/README.md ("Seed table" section).

320x180 by default, not 640x360: on 2 CPU cores a 640x360 frame renders in ~0.4 s and its
metrics take about as long again, so 32 jobs x 8 frames run well over 10 minutes; 320x180 x 6
frames runs in about 4.

    .venv/bin/python bench/seed_table.py [--resolution 320x180] [--frames 6] [--seeds 4] [--spp 1024]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pipeline.analysis import seed_table as st  # noqa: E402
from pipeline.batch.run import run_batch  # noqa: E402
from pipeline.batch.spec import loads  # noqa: E402
from pipeline.scaling.readme import replace_section  # noqa: E402
from pipeline.store import Store  # noqa: E402
from reports.context import DEFAULT_PARAMS, ReportContext  # noqa: E402
from reports.sections.overview import summary_rows  # noqa: E402

SPEC = """
name = "seed table"
scenes = {scenes}
backends = ["embree"]
methods = ["{previous}", "{ours}", "{bitterli}", "{combined}"]
seeds = {seeds}
frames = {frames}
resolution = [{w}, {h}]
[reference]
spp = {spp}
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resolution", default="320x180")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--out", default="results/seed_table")
    ap.add_argument("--no-readme", action="store_true")
    args = ap.parse_args()
    w, h = (int(v) for v in args.resolution.split("x"))
    scenes = [st.SHADOW_SCENE, *st.LEAK_SCENES]
    spec = loads(
        SPEC.format(
            scenes=str(scenes).replace("'", '"'),
            previous=st.PREVIOUS,
            ours=st.OURS,
            bitterli=st.BITTERLI,
            combined=st.COMBINED,
            seeds=list(range(args.seeds)),
            frames=args.frames,
            w=w,
            h=h,
            spp=args.spp,
        ),
        "<seed table>",
    )
    out = Path(args.out)
    summary = run_batch(spec, out / "visreuse.sqlite", out, progress=False)
    if summary.counts["failed"]:
        print(f"seed_table: {summary.counts['failed']} job(s) failed: {summary.problems}", file=sys.stderr)
        return 1
    with Store(out / "visreuse.sqlite") as store:
        rows = summary_rows(ReportContext.open(store, summary.run_id, out / "report"))
    rows = rows[(rows.params == DEFAULT_PARAMS) & (rows.backend == "embree")]
    ours = (
        f"Embree CPU, {platform.node()} {os.cpu_count()} cores, "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')}, {w}x{h}, {args.frames} frames "
        f"(frame 0 left out), {args.seeds} seeds, reference {args.spp} spp"
    )
    table = st.markdown(st.seed_table(rows), ours)
    differs = (
        f"What differs from the seed's setting: CPU (Embree, {os.cpu_count()} cores) not GPU, so absolute ms "
        f"are not comparable; {w}x{h} not 1920x1080; our scenes ({st.SHADOW_SCENE}: 40 small lights in a "
        "cluttered room; vpl_room: one white light and red/green walls, 256 VPLs, so the colour leak "
        "is in the indirect light like the seed's VPL scene; colour_leak: three coloured lights and "
        "blocker walls, direct light only) not the seed's; RMSPE is the mean over frames "
        f"1..{args.frames - 1} and {args.seeds} seeds against a {args.spp} spp reference (the seed's "
        "frame count and reference are not stated). Luminance bias = relative mean error of "
        "luminance; colour leak = docs/spec.md's leak metric (pipeline/metrics/colour_leak.py), measured "
        "where the reference is dark in one channel (none such in vpl_room: every region sees white "
        "light, hence '–'); colour bias = the part of the bias over the seeds that changes colour, "
        "not brightness, with the seeds' and the reference's noise taken out "
        "(pipeline/metrics/colour_bias.py), pooled over 8x8 blocks; an estimate at or under its "
        "floor is not resolved by the seeds (0.0%: below it). "
        "Rays/pixel is measured over all pixels, background and rejected spatial neighbours "
        "(32 px radius on a small image) included, so the default schedule's 2 rays a shaded "
        "pixel reads lower; both methods of a pair trace the same rays."
    )
    print(table)
    print()
    print(differs)
    if not args.no_readme:
        replace_section(
            "Seed table (bench/seed_table.py)",
            "`.venv/bin/python bench/seed_table.py` (a batch run; its report shows the same table).\n\n"
            f"{table}\n\n{differs}",
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
