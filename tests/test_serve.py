"""`visreuse serve`: the reports folder and the store's run history over HTTP on loopback, read-only."""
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
        st.record_job(run, "k", scene="a", backend="embree", method="restir", params={}, seed=0,
                      frames=2, status="ok")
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
