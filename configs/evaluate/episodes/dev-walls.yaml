# A tuning file of wall goals (round 21): every goal within 0.5 m of a wall, where the room's
# periodic textures repeat and most of the nav stack's failures fall (round 21: on the
# reported files, 55 of 78 failures have the goal's map place over 0.5 m off; the other tuning
# files hold few such goals, so a fix for them cannot show there). Settings may be chosen on
# it. 20-40 actions, no landmark in both views (checked on load), no start or goal within
# 0.5 m of a canonical or extended one, nor within 0.15 m of a tuning or held-out file's (the
# room is too full for more); starts and goals 0.5 m apart. Proposed by
# `scripts/find_episodes.py --n 12 --seed 131 --goal-wall 0.5 --tries 40000 --avoid default
# --avoid extended --avoid-loose dev --avoid-loose dev2 --avoid-loose dev3 --avoid-loose
# holdout --avoid-loose-m 0.15 --min-separation 0.5` (10 found).
room: default
episodes:
  - {name: A, start: [1.99, -1.87, 32.7], goal: [1.16, -2.75, 138.9]}  # 22 actions
  - {name: B, start: [1.22, 1.15, -90.8], goal: [1.06, 2.69, 38.9]}  # 24 actions
  - {name: C, start: [1.2, 1.81, 120.7], goal: [2.54, 0.84, -101.7]}  # 24 actions
  - {name: D, start: [1.64, -2.6, -140.0], goal: [2.81, -1.87, 44.4]}  # 20 actions
  - {name: E, start: [-1.42, 0.61, 13.8], goal: [-2.81, 1.92, 118.5]}  # 25 actions
  - {name: F, start: [1.49, 0.55, -168.9], goal: [2.6, 1.65, 10.9]}  # 23 actions
  - {name: G, start: [1.87, 0.06, -114.2], goal: [1.61, 2.5, 161.8]}  # 34 actions
  - {name: H, start: [-0.43, 0.63, -98.7], goal: [-1.64, 2.51, 37.5]}  # 30 actions
  - {name: I, start: [0.68, -2.36, 196.4], goal: [1.73, -2.65, -121.1]}  # 21 actions
  - {name: J, start: [0.43, -1.76, 12.1], goal: [-0.59, -2.78, 115.3]}  # 25 actions
