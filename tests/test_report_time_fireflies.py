"""The report's time-comparison, warm-up and firefly parts (reports/sections/time_and_fireflies.py)
from stored numbers alone: the seed-by-seed time ratio with its interval, the warm-up figure,
and the firefly flag beside the overview's RMSPE."""

from core.params import parse_sets
from pipeline.store import Store
from reports.build import build_report


def _job(store, run_id, key, method, seed, values):
    store.record_job(
        run_id,
        key,
        scene="cornell",
        backend="embree",
        method=method,
        params=parse_sets({}),
        seed=seed,
        frames=4,
        status="ok",
    )
    store.record_metrics(run_id, key, values)


def test_time_ratio_warmup_and_firefly_flag(tmp_path):
    with Store(tmp_path / "s.sqlite") as store:
        run_id = store.start_run({}, {"embree": "test"}, {})
        for s in range(8):
            drift = 1 + 0.1 * s  # the machine slows over the batch: each seed's pair alike
            warm = 120.0 if s == 0 else 0.0
            _job(
                store,
                run_id,
                f"r{s}",
                "restir",
                s,
                {"ms_frame": 10 * drift, "rmspe": 0.5, "firefly_share": 0.1, "warmup_ms": warm},
            )
            _job(
                store,
                run_id,
                f"w{s}",
                "wyman2021",
                s,
                {
                    "ms_frame": (9 + 0.01 * s) * drift,
                    "rmspe": 9.0,
                    "firefly_share": 0.99,
                    "rmspe.trimmed": 0.6,
                    "warmup_ms": 0.0,
                },
            )
        store.finish_run(run_id)
    html = build_report(
        tmp_path / "s.sqlite", run_id, tmp_path / "report", sections=("overview", "time_and_fireflies")
    ).read_text()
    assert 'id="time-and-fireflies"' in html
    # ratios 0.900 .. 0.907 seed by seed: median 0.9035, interval [x_(1), x_(8)] at 8 seeds
    assert "0.904 [0.900, 0.907]" in html or "0.903 [0.900, 0.907]" in html
    assert "1 of 8" in html and "120 [120, 120]" in html  # restir's seed 0 paid the warm-up
    # wyman2021's RMSPE is flagged in the overview and listed with its trimmed RMSPE
    assert "900.0% ⚑" in html and "99.0%" in html and "60.0%" in html
    assert "50.0% ⚑" not in html
    assert "99% of its squared error in the top 0.01% of pixels" in html  # the RMSPE matrix's flag
    # the ms/frame matrix's hover names the same seed-by-seed ratio
    assert "time / restir&#39;s, seed by seed: 0.90" in html
