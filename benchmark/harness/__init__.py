"""The run harness: config, jobs, dispatch, workers, timing, shards and the manifest."""
