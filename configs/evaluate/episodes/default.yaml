# Four spawn points with their goal views in the default room (poses: x m, y m, yaw degrees).
# Each start is 20-40 actions from its goal region along the shortest path, and the two views
# share no landmark (checked on load). Proposed by `scripts/find_episodes.py --n 4 --seed 2`.
room: default
episodes:
  - {name: A, start: [-0.43, -0.47, 62.2], goal: [-1.35, -1.14, 113.1]}   # 20 actions
  - {name: B, start: [2.37, -0.66, 47.5], goal: [2.61, -2.49, -104.7]}    # 29 actions
  - {name: C, start: [0.66, 2.01, 46.3], goal: [-0.79, 1.11, -148.7]}     # 24 actions
  - {name: D, start: [-0.1, -2.51, -153.0], goal: [0.31, -0.61, 17.0]}    # 25 actions
