# A second tuning file (round 6): choose settings here or on dev.yaml, never on default.yaml,
# extended.yaml or near.yaml. 20-40 actions, no landmark in both views (checked on load), no
# start or goal within 0.5 m of a canonical or extended start or goal; starts (and goals) 1 m
# apart. The room is full: 10 of the 13 have a start or goal within 0.5 m of a dev.yaml one.
# Proposed by `scripts/find_episodes.py --n 20 --seed 23 --avoid default --avoid extended
# --min-separation 1.0` (it found 13).
room: default
episodes:
  - {name: A, start: [1.44, 2.49, 24.1], goal: [-0.49, 1.93, 69.9]}  # 34 actions
  - {name: B, start: [0.86, -1.13, 109.6], goal: [1.62, -2.13, -17.4]}  # 21 actions
  - {name: C, start: [0.83, -2.8, -81.3], goal: [1.05, -1.3, 109.1]}  # 22 actions
  - {name: D, start: [-1.75, -0.73, -163.4], goal: [-0.04, 0.32, 110.5]}  # 30 actions
  - {name: E, start: [2.17, 0.16, -65.7], goal: [1.16, 2.41, 165.4]}  # 35 actions
  - {name: F, start: [-0.77, -1.42, 8.2], goal: [-2.49, -1.17, -72.6]}  # 29 actions
  - {name: G, start: [2.68, 1.45, -14.4], goal: [1.37, 1.41, 139.2]}  # 20 actions
  - {name: H, start: [-1.61, 1.96, 96.8], goal: [-2.77, 0.15, 6.8]}  # 34 actions
  - {name: I, start: [0.99, 1.11, 154.5], goal: [2.45, 0.02, -23.9]}  # 25 actions
  - {name: J, start: [-0.32, 0.28, -67.3], goal: [-1.57, 2.11, -14.5]}  # 36 actions
  - {name: K, start: [1.86, -2.52, -1.4], goal: [0.5, -2.45, -127.3]}  # 22 actions
  - {name: L, start: [2.78, -1.6, -21.1], goal: [1.35, 0.24, 0.9]}  # 40 actions
  - {name: M, start: [-0.61, 1.9, 78.3], goal: [-1.44, 0.4, 112.1]}  # 32 actions
