# The paper's protocol (docs/design.md, "The stop threshold and Table IV"): 5 trials per spawn point, 150 steps, 0.5 m / 45 degrees.
episodes: default
trials: 5
max_steps: 150
success_m: 0.5
success_deg: 45.0
policy: sample
