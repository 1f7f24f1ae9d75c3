"""`visreuse serve`: the reports folder and the store's run history, read-only over HTTP on
127.0.0.1 (loopback only: the store holds host names and paths, and nothing here authenticates).

    GET /runs.json       every run: id, started, finished, git revision, host, manifest, job
                         counts by status, regression count
    GET /<anything else> a file under OUT/reports/ (e.g. /run-3/index.html); nothing outside
                         it ('..', percent-encoded or not, absolute paths, symlinks out: 403/404)
"""

from __future__ import annotations

import functools
import json
import os
import sqlite3
import sys
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("serve", help="serve the reports and the run history read-only on 127.0.0.1")
    p.add_argument("--store", default="results/visreuse.sqlite", help="results store (SQLite)")
    p.add_argument("--out", default="results", help="the folder whose reports/ is served")
    p.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (0: any free one)")
    p.set_defaults(handler=handle)


def run_history(store_path: str | Path) -> list[dict]:
    # Opened read-only (mode=ro): serving must never migrate or write the store.
    conn = sqlite3.connect(f"file:{Path(store_path).resolve()}?mode=ro", uri=True)
    conn.row_factory = sqlite3.Row
    try:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        runs = [dict(r) for r in conn.execute("SELECT * FROM runs ORDER BY id")]
        for r in runs:
            for k in ("spec", "backend_versions", "package_versions"):
                r[k] = json.loads(r[k]) if r.get(k) else None
            r["jobs"] = {
                s: n
                for s, n in conn.execute(
                    "SELECT status, COUNT(*) FROM jobs WHERE run_id = ? GROUP BY status", (r["id"],)
                )
            }
            r["regressions"] = (
                conn.execute("SELECT COUNT(*) FROM regressions WHERE run_id = ?", (r["id"],)).fetchone()[0]
                if "regressions" in tables
                else 0
            )
        return runs
    finally:
        conn.close()


class Handler(SimpleHTTPRequestHandler):
    store_path: Path = Path()

    def do_GET(self):
        if self.path.split("?", 1)[0] == "/runs.json":
            try:
                body = json.dumps(run_history(self.store_path), indent=1, default=str).encode()
            except sqlite3.Error as e:
                self.send_error(503, f"results store: {e}")
                return
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
            return
        super().do_GET()

    def send_head(self):
        # SimpleHTTPRequestHandler drops '..' (also percent-encoded) and absolute parts, but it
        # follows symlinks: whatever a path resolves to must stay inside the reports folder.
        real = os.path.realpath(self.translate_path(self.path))
        root = os.path.realpath(self.directory)
        if real != root and not real.startswith(root + os.sep):
            self.send_error(403, "outside the reports folder")
            return None
        return super().send_head()

    def do_PUT(self):  # read-only: SimpleHTTPRequestHandler answers 501 for POST etc. already
        self.send_error(405)


def make_server(store: str | Path, out: str | Path, port: int) -> ThreadingHTTPServer:
    reports = Path(out) / "reports"
    reports.mkdir(parents=True, exist_ok=True)
    handler = type("StoreHandler", (Handler,), {"store_path": Path(store)})
    return ThreadingHTTPServer(("127.0.0.1", port), functools.partial(handler, directory=str(reports)))


def handle(args) -> int:
    if not Path(args.store).is_file():
        print(f"visreuse serve: no results store at {args.store}", file=sys.stderr)
        return 2
    server = make_server(args.store, args.out, args.port)
    print(f"http://127.0.0.1:{server.server_address[1]}/  (runs: /runs.json)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0
