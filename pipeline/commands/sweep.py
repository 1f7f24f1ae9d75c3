"""`visreuse sweep SCENE`: the cost/accuracy sweep of one scene (pipeline/batch/sweep_spec.py),
run by the batch runner, then a sweep report over its runs (reports/sweep_page.py)."""

from __future__ import annotations

import sys
from pathlib import Path


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--resolution {text!r}: expected WxH") from None
    return w, h


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="sweep ray budget, M_init, spatial_k and resolution for one scene; report accuracy against time and rays",
        description="Every method of the scene's effect plan over its ray-budget "
        "schedules, M_init and spatial_k at one resolution, and the "
        "ray budgets at a second, larger one; then RMSPE/FLIP vs "
        "ms/frame and rays/pixel with Pareto fronts.",
    )
    p.add_argument("scene", help="scene id or .usda path")
    p.add_argument("--backend", default="embree")
    p.add_argument("--out", default="results/sweep", help="job outputs (jobs/) and the report (report/)")
    p.add_argument("--store", default=None, help="results store (default: OUT/visreuse.sqlite)")
    p.add_argument("--seeds", type=int, default=1)
    p.add_argument("--frames", type=int, default=None, help="frames per job (default 6; --quick 3)")
    p.add_argument(
        "--resolution",
        type=_resolution,
        default=None,
        help="main size WxH (default 96x54; the second size is twice it)",
    )
    p.add_argument("--methods", help="comma-separated methods (default: the scene's effect plan)")
    p.add_argument("--quick", action="store_true", help="tiny sizes and fewer settings (a smoke test)")
    p.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="timing repeats, interleaved (every setting once per repeat: A B A B ...; "
        "default 3): ms/frame is the median with its 95%% interval, noisy when wider "
        "than 10%%. Repeats after the first render into OUT/repeats/rN (same images)",
    )
    p.add_argument("--readme", action="store_true", help="also write the tables into bench/README.md")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from pipeline.batch.run import run_batch
    from pipeline.batch.spec import SpecError
    from pipeline.batch.sweep_spec import sweep_specs
    from reports.sweep_page import build_sweep_page

    if args.seeds < 1 or args.repeats < 1:
        print("visreuse sweep: --seeds and --repeats must be >= 1", file=sys.stderr)
        return 2
    try:
        specs = sweep_specs(
            args.scene,
            args.backend,
            seeds=args.seeds,
            frames=args.frames,
            resolution=args.resolution,
            quick=args.quick,
            methods=args.methods.split(",") if args.methods else None,
        )
    except SpecError as e:
        print(f"visreuse sweep: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    store = args.store or str(out / "visreuse.sqlite")
    runs: list[list[int]] = [[] for _ in specs]  # per spec: its run of every repeat
    failed = 0
    for repeat in range(args.repeats):
        # A repeat is a results folder of its own, so its jobs render again (the cache is per folder).
        folder = out if repeat == 0 else out / "repeats" / f"r{repeat}"
        for i, spec in enumerate(specs):
            summary = run_batch(spec, store, folder, progress=not args.no_progress)
            for problem in summary.problems:
                print(f"visreuse sweep: {problem}", file=sys.stderr)
            c = summary.counts
            assert spec.resolution is not None  # sweep_specs gives every spec its resolution
            print(
                f"run {summary.run_id} ({spec.resolution[0]}x{spec.resolution[1]}, repeat {repeat + 1}/"
                f"{args.repeats}): {c['ok']} ok ({c['cached']} cached), {c['failed']} failed, "
                f"{c['skipped']} skipped",
                file=sys.stderr,
            )
            runs[i].append(summary.run_id)
            failed += c["failed"]
            if c["ok"] == 0:
                print(f"visreuse sweep: nothing rendered for {args.scene} on {args.backend}", file=sys.stderr)
                return 2
    index = build_sweep_page(store, [r[0] for r in runs], out / "report", timing_runs=runs)
    if args.readme:
        from pipeline.commands.bench import machine
        from pipeline.scaling.readme import replace_section

        replace_section(
            f"Sweep (visreuse sweep {args.scene})",
            f"`visreuse sweep {args.scene} --backend {args.backend} --readme`; machine: {machine()}. "
            f"Each setting of pipeline/batch/sweep_spec.py's grid ran {args.repeats} times, interleaved; "
            "ms is the median over every steady frame of the repeats with its 95% order-statistic "
            "interval [lo–hi], `noisy` when wider than 10% of the median.\n\n"
            + (index.parent / "sweep.md").read_text(),
        )
    print(index)
    return 1 if failed else 0
