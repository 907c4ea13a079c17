# A few seconds of exploration: small datasets by hand (the tests use a smaller one of their own).
steps: 600
shard_size: 200
