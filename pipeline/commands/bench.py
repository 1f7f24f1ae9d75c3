"""`visreuse bench`: the scaling benchmarks (pipeline/scaling): cost per frame as emitters,
triangles and pixels grow, each backend on the same scene, and the Embree backend against raw
Embree ray throughput. Writes results.json/.csv, SVG plots and bench.md into --out."""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench",
        help="scaling benchmarks: lights, triangles, resolution, backends",
        description="Benchmarks only (no pass/fail). Light sampling should stay "
        "O(1) a sample: ns per initial candidate should stay flat as "
        "emitters grow.",
    )
    p.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test of the outputs)")
    p.add_argument("--out", default="results/bench", help="output folder")
    p.add_argument(
        "--backends", help="comma-separated backends to compare (default: every available one; --quick: embree)"
    )
    p.add_argument("--readme", action="store_true", help="also write the tables into bench/README.md")
    p.add_argument(
        "--suite",
        choices=("scaling", "batch", "all"),
        default="scaling",
        help="scaling: lights, triangles, moving, resolution, backends (default); batch: the batch "
        "runner's jobs a minute and overhead share per backend on --batch-spec (minutes); all: both",
    )
    p.add_argument(
        "--batch-spec",
        help="spec of the batch suite (default: bench/batch_spec.toml, a fixed subset of the default batch)",
    )
    p.add_argument(
        "--repeats",
        type=int,
        default=None,
        help="interleaved repeats of every measurement (A B A B ...; default 3, --quick 1): "
        "figures are medians with a 95%% interval, marked noisy when it is wider than 10%%",
    )
    p.set_defaults(handler=handle)


def machine() -> str:
    # OMP_WAIT_POLICY matters on a shared machine: with OpenMP's default spinning, a pass's
    # barrier waits for a descheduled thread's time slice (a 96x54 frame: ~40 ms, passive ~8 ms).
    return (
        f"{platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores, "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')}"
    )


def handle(args) -> int:
    from pipeline.scaling import output, suites
    from pipeline.scaling.readme import replace_section

    sizes = suites.QUICK if args.quick else suites.FULL
    backends = (
        args.backends.split(",") if args.backends else (["embree"] if args.quick else suites.available_backends())
    )
    out = Path(args.out)
    load_before = os.getloadavg()[0]  # the machine may be shared: say how busy it was
    repeats = args.repeats or (1 if args.quick else 3)
    if repeats < 1:
        print("visreuse bench: --repeats must be >= 1", file=sys.stderr)
        return 2
    rows, batch_rows = [], []
    if args.suite in ("scaling", "all"):
        for row in suites.run_suites(sizes, backends, repeats=repeats):
            print(
                f"{row['suite']:>10} {row['scene']:>16} {row['backend']:>8} {row['width']}x{row['height']} "
                f"(repeat {row['repeat'] + 1}/{repeats}): {row['ms_frame']:.2f} ms/frame",
                file=sys.stderr,
                flush=True,
            )
            rows.append(row)
    if args.suite in ("batch", "all"):
        from pipeline.scaling import batch

        batch_backends = args.backends.split(",") if args.backends else suites.available_backends()
        for row in batch.run_batch_suite(args.batch_spec or batch.DEFAULT_SPEC, batch_backends, repeats):
            print(
                f"     batch {row['backend']:>8} (repeat {row['repeat'] + 1}/{repeats}): {row['jobs']} jobs in "
                f"{row['wall_s']:.1f} s, render {row['render_s']:.1f} s, overhead {row['overhead_share']:.0%} "
                f"(score {row['score_s']:.1f} s, job recording {row['recording_s']:.1f} s, renderer start-up and "
                f"output {row['startup_s']:.1f} s, workers and store {row['workers_s']:.1f} s, plan {row['plan_s']:.1f} s)",
                file=sys.stderr,
                flush=True,
            )
            batch_rows.append(row)
        batch_rows = batch.aggregate(batch_rows)
    df = output.frame(suites.aggregate(rows) + batch_rows)
    load = (load_before, os.getloadavg()[0])
    meta = {
        "machine": machine(),
        "quick": args.quick,
        "method": suites.METHOD,
        "frames": sizes.frames,
        "load_average_1min": list(load),
        "repeats": repeats,
        "interval": "order-statistic 95% interval of the median over every steady frame of the "
        "interleaved repeats; noisy: wider than 10% of the median",
    }
    output.write_data(df, out, meta)
    output.write_plots(df, out)
    md = (
        f"Machine: {meta['machine']} (1-minute load average {load[0]:.1f} before, {load[1]:.1f} after: "
        f"other work shares the cores). Method {suites.METHOD}, {sizes.frames} frames, {repeats} interleaved repeats; "
        f"ms/frame is the median over frames 1.. of every repeat with its 95% order-statistic interval "
        f"[lo, hi], marked noisy when wider than 10% of the median; lights/triangles scenes at {sizes.scene_resolution[0]}x{sizes.scene_resolution[1]}, "
        f"backends at {sizes.backend_resolution[0]}x{sizes.backend_resolution[1]}.\n\n" + output.markdown(df)
    )
    (out / "bench.md").write_text(md)
    if args.readme and args.suite == "batch":
        replace_section(
            "Batch throughput (visreuse bench --suite batch)",
            "`visreuse bench --suite batch [--batch-spec FILE] [--repeats N] --readme` "
            "(pipeline/scaling/batch.py): each backend's part of the spec from an empty results "
            "folder, backends interleaved over the repeats; overhead share = 1 - render time "
            "(sum of render.json frame timings) / run_batch wall time, and the rest split into run_batch's "
            "phases (pipeline/batch/phases.py).\n\n" + md,
        )
    elif args.readme:
        replace_section(
            "Scaling (visreuse bench)",
            "`visreuse bench [--quick] [--out DIR] [--readme]` "
            "(pipeline/scaling/). Generated scenes: N emissive triangles over a floor with box "
            "occluders (total power fixed); a tessellated sphere occluder under four sphere "
            "lights; resolution on petit_coin. `ns/candidate` = initial-pass ms / (pixels x "
            "m_init): flat means O(1) light sampling a candidate. `total/raw` = frame ms over "
            "the same binary's bare Embree loop over the frame's shadow rays "
            "(--raw-ray-baseline).\n\n" + md,
        )
    print(out / "results.json")
    return 0
