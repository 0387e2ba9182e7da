"""The closed-loop bench: plan, runs, recordings, rows, report, Dask."""
