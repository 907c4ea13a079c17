# A held-out file (round 20): no setting is ever chosen on it. It was made before any run on it,
# to check on fresh episodes what the tuning files chose: round 20 runs today's default and
# round 20's registered variant on it once, after the decision, for seeds 0-2, and reports both
# whatever they show. 20-40 actions, no landmark in both views (checked on load), no start or
# goal within 0.5 m of a canonical or extended one, nor within 0.15 m of a tuning file's (dev,
# dev2, dev3: the room is too full for more); starts and goals 0.5 m apart. Proposed by
# `scripts/find_episodes.py --n 16 --seed 97 --avoid default --avoid extended --avoid-loose dev
# --avoid-loose dev2 --avoid-loose dev3 --avoid-loose-m 0.15 --min-separation 0.5`.
room: default
episodes:
  - {name: A, start: [2.13, 0.4, 125.4], goal: [1.53, -1.99, -166.2]}  # 31 actions
  - {name: B, start: [-2.06, -1.03, 191.5], goal: [-0.62, -1.48, -94.5]}  # 23 actions
  - {name: C, start: [1.09, 1.59, -49.9], goal: [-0.62, 1.74, 115.0]}  # 24 actions
  - {name: D, start: [-0.71, 0.54, -19.7], goal: [-1.84, 0.73, -117.0]}  # 20 actions
  - {name: E, start: [1.74, -1.65, -7.7], goal: [0.58, -1.31, 137.2]}  # 21 actions
  - {name: F, start: [-0.15, -0.94, -138.6], goal: [1.46, 0.97, -6.4]}  # 34 actions
  - {name: G, start: [2.8, 0.6, -16.1], goal: [1.69, 0.49, 104.2]}  # 20 actions
  - {name: H, start: [-0.7, 1.63, 56.0], goal: [-2.82, 1.63, -15.7]}  # 34 actions
  - {name: I, start: [1.31, 0.83, -83.5], goal: [1.54, 2.05, -2.5]}  # 20 actions
  - {name: J, start: [-1.8, 2.74, 82.2], goal: [-0.7, 0.56, -76.3]}  # 30 actions
  - {name: K, start: [1.66, 1.89, 94.8], goal: [-0.12, 0.45, -89.0]}  # 28 actions
  - {name: L, start: [-0.87, -1.82, -186.2], goal: [1.23, -1.34, 13.4]}  # 28 actions
  - {name: M, start: [0.39, -1.97, 130.0], goal: [2.08, -2.09, 36.4]}  # 21 actions
  - {name: N, start: [0.95, -2.67, 196.6], goal: [2.01, -2.68, -113.7]}  # 24 actions
  - {name: O, start: [-0.52, -1.42, 141.8], goal: [0.4, -2.6, -31.8]}  # 21 actions
  - {name: P, start: [2.35, -2.05, -55.5], goal: [0.04, -1.27, 57.6]}  # 35 actions
