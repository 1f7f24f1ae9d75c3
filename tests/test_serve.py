"""`visreuse serve`: the reports folder and the store's run history over HTTP on loopback, read-only."""

import http.client
import json
import threading
import urllib.error
import urllib.request

import pytest

from pipeline.commands.serve import make_server
from pipeline.store import Store


def test_serves_run_history_and_reports_read_only(tmp_path):
    with Store(tmp_path / "s.sqlite") as st:
        run = st.start_run({"scenes": ["a"]}, {"embree": "1"}, {}, "abc123", "host")
        st.record_job(run, "k", scene="a", backend="embree", method="restir", params={}, seed=0, frames=2, status="ok")
        st.record_regressions(run, None, [{"kind": "nan", "message": "a: flip went NaN"}])
        st.finish_run(run)
    (tmp_path / "reports" / f"run-{run}").mkdir(parents=True)
    (tmp_path / "reports" / f"run-{run}" / "index.html").write_text("<h1>report</h1>")
    before = (tmp_path / "s.sqlite").read_bytes()
    server = make_server(tmp_path / "s.sqlite", tmp_path, 0)
    assert server.server_address[0] == "127.0.0.1"
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    base = f"http://127.0.0.1:{server.server_address[1]}"
    try:
        runs = json.loads(urllib.request.urlopen(f"{base}/runs.json", timeout=10).read())
        assert [r["id"] for r in runs] == [run]
        assert runs[0]["git_revision"] == "abc123" and runs[0]["jobs"] == {"ok": 1}
        assert runs[0]["regressions"] == 1 and runs[0]["spec"] == {"scenes": ["a"]}
        assert urllib.request.urlopen(f"{base}/run-{run}/index.html", timeout=10).read() == b"<h1>report</h1>"
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(urllib.request.Request(f"{base}/runs.json", data=b"x", method="POST"), timeout=10)
        assert e.value.code in (405, 501)
    finally:
        server.shutdown()
        server.server_close()
    assert (tmp_path / "s.sqlite").read_bytes() == before


@pytest.fixture
def served(tmp_path):
    """A served results folder with a secret beside reports/ and symlinks pointing out of it."""
    with Store(tmp_path / "s.sqlite") as st:
        st.finish_run(st.start_run({}, {}, {}, "abc", "host"))
    reports = tmp_path / "reports"
    (reports / "run-1").mkdir(parents=True)
    (reports / "run-1" / "index.html").write_text("report")
    (tmp_path / "secret.txt").write_text("SECRET")
    (reports / "leak.txt").symlink_to(tmp_path / "secret.txt")
    (reports / "up").symlink_to(tmp_path)
    server = make_server(tmp_path / "s.sqlite", tmp_path, 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server.server_address[1], tmp_path
    server.shutdown()
    server.server_close()


@pytest.mark.parametrize(
    "path",
    [
        "/../secret.txt",
        "/run-1/../../secret.txt",
        "/%2e%2e/secret.txt",
        "/%2E%2E%2Fsecret.txt",
        "/run-1/%2e%2e/%2e%2e/secret.txt",
        "/..%2f..%2fsecret.txt",
        "//etc/passwd",
        "/etc/passwd",
        "/%2Fetc%2Fpasswd",
        "/leak.txt",
        "/up/secret.txt",
        "/up/s.sqlite",
        "/up/",
    ],
)
def test_serve_refuses_paths_out_of_the_reports_folder(served, path):
    port, tmp = served
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.request("GET", path)  # sent as written: no client-side normalisation
    response = conn.getresponse()
    body = response.read()
    conn.close()
    assert response.status in (403, 404), (path, response.status)
    assert b"SECRET" not in body and b"root:" not in body and b"SQLite" not in body


def test_serve_still_serves_inside_the_folder(served):
    port, _ = served
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.request("GET", "/run-1/index.html")
    response = conn.getresponse()
    assert response.status == 200 and response.read() == b"report"


def test_serve_reads_while_a_batch_writes(tmp_path):
    # The store is in WAL mode: /runs.json answers while a writer commits job after job (as a
    # batch does) and even while a writer holds its write lock, which in SQLite's default
    # rollback-journal mode blocks every reader until it ends (serve would answer 503).
    path = tmp_path / "s.sqlite"
    with Store(path) as st:
        run = st.start_run({}, {}, {}, "abc", "host")
        assert st.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    server = make_server(path, tmp_path, 0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    url = f"http://127.0.0.1:{server.server_address[1]}/runs.json"
    done = threading.Event()

    def batch():
        with Store(path) as st:
            for i in range(300):
                st.record_job(
                    run, f"k{i}", scene="a", backend="embree", method="restir", params={}, seed=i, frames=2, status="ok"
                )
                st.record_metrics(run, f"k{i}", {"rmspe": 0.1 * i})
        done.set()

    writer = threading.Thread(target=batch)
    writer.start()
    try:
        seen = []
        while not done.is_set():
            seen.append(json.loads(urllib.request.urlopen(url, timeout=10).read())[0]["jobs"].get("ok", 0))
        writer.join()
        assert len(seen) >= 2 and seen == sorted(seen)  # every read answered, never backwards
        with Store(path) as st:
            st.conn.execute("BEGIN EXCLUSIVE")
            st.conn.execute("DELETE FROM jobs")  # uncommitted: readers see the old state
            runs = json.loads(urllib.request.urlopen(url, timeout=10).read())
            st.conn.rollback()
        assert runs[0]["jobs"] == {"ok": 300}
    finally:
        server.shutdown()
        server.server_close()
