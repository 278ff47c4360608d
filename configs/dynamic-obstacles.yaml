# dynamic-obstacles: MiniGrid Dynamic-Obstacles 6x6, fixed start (MiniGrid-Dynamic-Obstacles-6x6-v0,
# 3 balls), chosen as learnable by PPO on this machine.
domain:
  name: dynamic-obstacles
  options:
    size: 6
    random_start: false
    remove: 1        # balls removed by the relaxation
fuzz:
  pairs: 500         # paper: 500 pairs for dynamic-obstacles
  ct: 1.0            # not in π-fuzz: about one ball or wall entering or leaving the view
  fmb: 10            # not in π-fuzz: a 6x6 room is crossed in about 8 moves
  p_seed: 0.8
  p_policy: 0.2
oracle:
  runs: 5            # N paired runs per pair (the paper gives no N)
  batch: 64          # live episodes per worker
  workers: null      # default: as many as the free CPUs of the Ray cluster hold
  num_cpus: 1
  resources: {}      # e.g. {oracle: 1} to place workers on nodes offering that resource
  reset_episodes: 20 # episodes from ordinary resets, for the expected reward
seed: 0
