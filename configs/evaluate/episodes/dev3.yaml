# A third tuning file (round 15): choose settings here, on dev.yaml or on dev2.yaml, never on
# default.yaml, extended.yaml or near.yaml. 20-40 actions, no landmark in both views (checked
# on load), no start or goal within 0.5 m of a canonical or extended start or goal, nor within
# 0.3 m of a dev.yaml or dev2.yaml one (the room has no room for 0.5 m from all four files);
# starts (and goals) 0.6 m apart; episode F of the proposal is left out (its start is 0.2999 m from
# a dev2 goal after rounding). Made to re-test round 15's closure cap on episodes no choice
# had seen. Proposed by `scripts/find_episodes.py --n 12 --seed 41 --avoid default --avoid
# extended --avoid-loose dev --avoid-loose dev2 --min-separation 0.6`.
room: default
episodes:
  - {name: A, start: [2.47, -1.59, 23.6], goal: [0.31, -1.11, -134.3]}  # 29 actions
  - {name: B, start: [1.19, 0.54, -104.7], goal: [2.48, 1.14, 77.6]}  # 23 actions
  - {name: C, start: [-1.78, 2.38, 43.1], goal: [-2.7, 1.74, -16.8]}  # 25 actions
  - {name: D, start: [0.44, -2.14, -194.3], goal: [1.99, -1.19, 23.6]}  # 24 actions
  - {name: E, start: [0.14, 2.1, 11.0], goal: [-1.0, 0.53, 169.4]}  # 26 actions
  - {name: G, start: [-0.98, 1.75, -33.2], goal: [-2.2, 1.24, -106.2]}  # 20 actions
  - {name: H, start: [0.21, -1.18, 141.5], goal: [2.47, -1.83, 63.4]}  # 32 actions
  - {name: I, start: [1.46, -2.54, -107.3], goal: [1.52, -0.06, 163.7]}  # 36 actions
  - {name: J, start: [2.73, 0.97, -29.9], goal: [1.39, 0.69, 115.4]}  # 23 actions
  - {name: K, start: [1.67, 2.82, 0.7], goal: [0.12, 2.14, 121.3]}  # 26 actions
  - {name: L, start: [1.25, 2.07, 39.7], goal: [-0.88, 1.76, -135.8]}  # 27 actions
