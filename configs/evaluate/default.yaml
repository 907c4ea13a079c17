# The paper's protocol (DESIGN §6): 5 trials per spawn point, 150 steps, 0.5 m / 45 degrees.
episodes: default
trials: 5
max_steps: 150
success_m: 0.5
success_deg: 45.0
policy: sample
