"""Running campaigns: the executors (serial, process pool, Dask) and the pipeline."""
