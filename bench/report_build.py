"""Time the HTML report of a finished batch built by this tree and by others, interleaved, with the
FLIP maps already cached (as inside `visreuse run`, whose scoring computed them), and check that
the reports show the same thing:

    .venv/bin/python bench/report_build.py --store COPY/store.sqlite [--against DIR ...] [--rounds 4]

DIR holds an older revision, e.g. `mkdir DIR && git archive REV | tar -x -C DIR` (it uses this
tree's .venv). The first build of this tree computes the maps (the scenes section) and keeps them
in --flip-cache; every timed build loads them first. Each build runs in a fresh interpreter: wall
seconds, its CPU seconds and its children's (the preview's pyvista process), the 1-min load.
Then each other tree's report is compared with this tree's: every PNG decoded (pixels equal),
every SVG up to its date and its hashed clip/marker ids (numbers equal), the other files byte for
byte (index.html holds the run's git revision from the store: the same for both)."""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import json, os, pickle, resource, shutil, sys, time
from pathlib import Path
import pipeline.metrics.flip as flip
from pipeline.store import Store
from reports.build import build_report

def main():
    store, out, cache = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    if cache.exists():
        flip._maps._values.update(pickle.loads(cache.read_bytes()))
    else:
        from reports.context import ReportContext
        from reports.sections import scene
        with Store(store) as s:
            scene.build(ReportContext.open(s, s.latest_run(), out))
        cache.write_bytes(pickle.dumps(dict(flip._maps._values)))
    shutil.rmtree(out, ignore_errors=True)
    load, t, c = os.getloadavg()[0], time.perf_counter(), time.process_time()
    build_report(store, None, out)
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(json.dumps({"wall": time.perf_counter() - t, "cpu": time.process_time() - c,
                      "children": ru.ru_utime + ru.ru_stime, "load": load}))

if __name__ == "__main__":
    main()
"""
NUMBER = re.compile(r"-?\d+\.?\d*(?:e[-+]?\d+)?")
HASHED_ID = re.compile(r'(?<=[#"])[mp][0-9a-f]{10}\b')  # clip paths and markers: salted hashes


def once(tree: Path, store: Path, out: Path, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    r = subprocess.run(
        [sys.executable, "-c", CHILD, str(store), str(out), str(cache)],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(r.stdout.strip().splitlines()[-1])


def _svg(path: Path) -> tuple[str, list[float]]:
    text = re.sub(r"<dc:date>.*?</dc:date>", "", path.read_text())
    ids: dict[str, str] = {}
    text = HASHED_ID.sub(lambda m: ids.setdefault(m.group(0), f"ID{len(ids)}"), text)
    return NUMBER.sub("N", text), [float(x) for x in NUMBER.findall(text)]


def _pixels(path: Path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    spec, pixels = inp.spec(), inp.read_image(oiio.UINT8)
    inp.close()
    return (spec.width, spec.height, spec.nchannels), pixels


def differences(a: Path, b: Path) -> list[str]:
    """What differs between two report folders (see the module doc); [] when nothing does."""
    import numpy as np

    files = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    other = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    found = [f"only in one: {sorted(map(str, files ^ other))}"] if files != other else []
    for rel in sorted(files & other):
        if rel.suffix == ".png":
            (sa, pa), (sb, pb) = _pixels(a / rel), _pixels(b / rel)
            same = sa == sb and np.array_equal(pa, pb)
        elif rel.suffix == ".svg":
            (ta, na), (tb, nb) = _svg(a / rel), _svg(b / rel)
            same = ta == tb and na == nb
        else:
            same = rel.name == "manifest.json" or (a / rel).read_bytes() == (b / rel).read_bytes()
        if not same:
            found.append(str(rel))
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", type=Path, required=True, help="a copy of a finished batch's store.sqlite")
    ap.add_argument("--against", type=Path, action="append", default=[], help="another revision's tree")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--out", type=Path, default=Path("/tmp/report_build_bench"))
    ap.add_argument("--flip-cache", type=Path, help="default: OUT/flip_maps.pkl")
    args = ap.parse_args()
    trees = {"this tree": ROOT} | {str(t): t.resolve() for t in args.against}
    cache = args.flip_cache or args.out / "flip_maps.pkl"
    args.out.mkdir(parents=True, exist_ok=True)
    outs = {name: args.out / f"report{i}" for i, name in enumerate(trees)}
    runs: dict[str, list[dict]] = {name: [] for name in trees}
    for r in range(args.rounds):
        for name, tree in trees.items():
            runs[name].append(once(tree, args.store.resolve(), outs[name], cache))
            print(json.dumps({"round": r + 1, "tree": name} | {k: round(v, 2) for k, v in runs[name][-1].items()}))
    for name, rs in runs.items():
        med = {k: statistics.median(x[k] for x in rs) for k in ("wall", "cpu", "children")}
        loads = [x["load"] for x in rs]
        print(
            f"{name}: median wall {med['wall']:.1f} s, CPU {med['cpu']:.1f} + children {med['children']:.1f} s "
            f"over {len(rs)} (load {min(loads):.1f}-{max(loads):.1f})"
        )
    for name in list(trees)[1:]:
        diff = differences(outs["this tree"], outs[name])
        print(f"{name} against this tree: {'the same report' if not diff else f'{len(diff)} differ: {diff[:5]}'}")


if __name__ == "__main__":
    main()
