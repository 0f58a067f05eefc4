"""`bakery batch`: many assets, each one task on Dask distributed (runner.py)."""

from bakery.batch.runner import Asset, run, run_asset, stop_bakes, summary_path, up_to_date  # noqa: F401
