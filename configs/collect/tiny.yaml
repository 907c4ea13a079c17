# A few seconds of exploration for tests and the quick-start.
steps: 600
shard_size: 200
