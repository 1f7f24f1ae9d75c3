"""The HTML report: one offline folder (index.html, images/, plots/, assets/) built from the
results store. `reports.build.build_report(store_path, run_id, out)`."""
