"""Benchmark (not a test): the talk's table reproduced in ratio on the Embree backend.

petit_coin (shadow noise) with wyman2021 vs tokuyoshi2024 at the default 2 rays/pixel schedule,
and vpl_room (the talk's kind: colour leak in VPL light) and colour_leak (coloured lights, direct)
with bitterli2020 vs tokuyoshi2024+bitterli2020, against a high-spp reference,
run as an ordinary batch (pipeline.batch) so the run's report shows the same table (section
"talk table", reports/sections/talk_table.py). Prints the markdown table and writes it into
bench/README.md ("Talk table" section).

320x180 by default, not 640x360: on 2 CPU cores a 640x360 frame renders in ~0.4 s and its
metrics take about as long again, so 32 jobs x 8 frames run well over 10 minutes; 320x180 x 6
frames runs in about 4.

    .venv/bin/python bench/talk_table.py [--resolution 320x180] [--frames 6] [--seeds 4] [--spp 1024]

With --spec (pipeline/batch/talk_scale_spec.toml: the talk's scale, 1920x1080, 8 seeds) it runs
that spec instead and prints the table with seed intervals (pipeline/analysis/talk_table.py
interval_table) into its own section of bench/README.md; --run N reads run N of the --out
folder's store (e.g. one `visreuse run` made) instead of running:

    .venv/bin/python bench/talk_table.py --spec pipeline/batch/talk_scale_spec.toml [--out DIR] [--run N]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.exr import read_exr  # noqa: E402
from pipeline.analysis import talk_table as st  # noqa: E402
from pipeline.batch.run import run_batch  # noqa: E402
from pipeline.batch.spec import load, loads  # noqa: E402
from pipeline.scaling.readme import replace_section  # noqa: E402
from pipeline.store import Store  # noqa: E402
from renderers.base import RenderResult  # noqa: E402
from reports.context import DEFAULT_PARAMS, ReportContext  # noqa: E402

SCALE_SECTION = "Seed table at the talk's scale (bench/talk_table.py --spec)"

SPEC = """
name = "talk table"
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
    ap.add_argument(
        "--out", default=None, help="results folder (default results/talk_table, with --spec results/talk_scale)"
    )
    ap.add_argument("--spec", default=None, help="a batch spec to run instead (the table with seed intervals)")
    ap.add_argument("--run", type=int, default=None, help="with --spec: read this run of --out's store, do not run")
    ap.add_argument("--no-readme", action="store_true")
    args = ap.parse_args()
    if args.spec:
        return at_scale(args)
    args.out = args.out or "results/talk_table"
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
        "<talk table>",
    )
    out = Path(args.out)
    summary = run_batch(spec, out / "visreuse.sqlite", out, progress=False)
    if summary.counts["failed"]:
        print(f"talk_table: {summary.counts['failed']} job(s) failed: {summary.problems}", file=sys.stderr)
        return 1
    wide, noise = scored_jobs(out, summary.run_id)
    ours = (
        f"Embree CPU, {platform.node()} {os.cpu_count()} cores, "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')}, {w}x{h}, {args.frames} frames "
        f"(frame 0 left out), {args.seeds} seeds, reference {args.spp} spp"
    )
    table = st.interval_markdown(st.interval_table(wide, noise), ours)
    differs = (
        f"What differs from the talk's setting: CPU (Embree, {os.cpu_count()} cores) not GPU, so absolute ms "
        f"are not comparable; {w}x{h} not 1920x1080; our scenes ({st.SHADOW_SCENE}: 40 small lights in a "
        "cluttered room; vpl_room: one white light and red/green walls, 256 VPLs, so the colour leak "
        "is in the indirect light like the talk's VPL scene; colour_leak: three coloured lights and "
        "blocker walls, direct light only) not the talk's; RMSPE is the mean over frames "
        f"1..{args.frames - 1} and {args.seeds} seeds against a {args.spp} spp reference (the talk's "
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
            "Seed table (bench/talk_table.py)",
            "`.venv/bin/python bench/talk_table.py` (a batch run; its report shows the same table).\n\n"
            f"{table}\n\n{differs}",
        )
    return 0


def trimmed(out: str, reference) -> float:
    """The job's trimmed RMSPE (talk_table.trimmed_rmspe), mean over its steady frames as RMSPE is."""
    frames = RenderResult.load(out).frames
    frames = frames[1:] if len(frames) > 1 else frames
    return sum(st.trimmed_rmspe(read_exr(f).rgb, reference) for f in frames) / len(frames)


def scored_jobs(out: Path, run_id: int):
    """(the run's ok Embree jobs at the default parameters, one row a job; scene -> its
    reference's noise, talk_table.reference_noise), with `rmspe.trimmed` computed from the
    images where a store scored before the batch did (pipeline/metrics/fireflies.py)."""
    with Store(out / "visreuse.sqlite") as store:
        wide = ReportContext.open(store, run_id, out / "report").wide
    wide = wide[(wide.params == DEFAULT_PARAMS) & (wide.backend == "embree") & (wide.status == "ok")].copy()
    noise, refs = {}, {}
    for ref in wide[wide.method == "reference"].itertuples():
        frame = read_exr(RenderResult.load(ref.out).frames[-1])
        noise[ref.scene], refs[ref.scene] = st.reference_noise(frame.rgb, frame.var), frame.rgb
    shadow = (wide.scene == st.SHADOW_SCENE) & wide.method.isin([st.PREVIOUS, st.OURS])
    if "rmspe.trimmed" not in wide or wide.loc[shadow, "rmspe.trimmed"].isna().any():
        wide.loc[shadow, "rmspe.trimmed"] = [trimmed(o, refs[st.SHADOW_SCENE]) for o in wide[shadow].out]
    return wide[wide.method != "reference"], noise


def at_scale(args) -> int:
    """The spec's run (or run --run of its store) -> the interval table, printed and in bench/README.md."""
    spec, out = load(args.spec), Path(args.out or "results/talk_scale")
    run_id = args.run
    if run_id is None:
        summary = run_batch(spec, out / "visreuse.sqlite", out, progress=False)
        if summary.counts["failed"]:
            print(f"talk_table: {summary.counts['failed']} job(s) failed: {summary.problems}", file=sys.stderr)
            return 1
        run_id = summary.run_id
    wide, noise = scored_jobs(out, run_id)
    w, h = spec.resolution or ("scene", "resolution")
    setting = (
        f"Embree CPU, {platform.node()} {os.cpu_count()} cores, {w}x{h}, {spec.frames} frames (frame 0 left "
        f"out), {len(spec.seeds)} seeds, reference {spec.reference_spp} spp"
    )
    table = st.interval_markdown(st.interval_table(wide, noise), setting)
    notes = "; ".join(
        f"{scene}'s reference: {100 * n:.1f}% rms relative noise a pixel, {100 * se:.3f}% SE of its mean"
        for scene, (n, se) in sorted(noise.items())
    )
    notes += (
        ". Each figure is the mean over the seeds with its 95% t interval; ratios and differences are "
        "taken seed by seed (the two methods of a pair share the seed's random streams). RMSPE is "
        "scored on the steady frames (frame 0, with no temporal history, left out). Against a "
        "noisy reference a method's RMSPE reads sqrt(RMSPE^2 + n^2), n the reference's rms relative "
        "noise a pixel (from its var channels): the row 'noise taken out' divides sqrt(RMSPE^2 - n^2) "
        "seed by seed; the luminance biases against the reference carry its mean's SE in their "
        "interval, the darkening over restir's luminance does not need it (one reference for both). "
        "'top 0.01% of pixels left out': RMSPE without the pixels of largest squared relative error "
        "(talk_table.trimmed_rmspe). Colour leak: docs/spec.md's metric, '–' where the reference has "
        "no pixel dark in one channel (vpl_room's white light); colour bias: its part of the bias "
        "over the seeds that changes colour, with its noise floor (pipeline/metrics/colour_bias.py)."
    )
    print(table)
    print()
    print(notes)
    if not args.no_readme:
        replace_section(
            SCALE_SECTION,
            f"`.venv/bin/python bench/talk_table.py --spec {args.spec}` (run {run_id}).\n\n{table}\n\n{notes}",
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
