"""The run harness: config and its schema, jobs, dispatch (the process pool and its workers, dask, serial),
timing limits, shards and the manifest."""
