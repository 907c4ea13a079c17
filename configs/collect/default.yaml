# ZSI exploration (docs/design.md, "Exploration data"); values override CollectConfig's defaults.
noop_prob: 0.05
repeat_max: 5
noop_repeat_max: 2
bump_turn_min_deg: 90
bump_turn_max_deg: 270
shard_size: 2000
