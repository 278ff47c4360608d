# intersection: highway-env intersection-v0 (default config: 15 observed vehicles x 7 features,
# 3 target speeds, 13 s episodes at 1 Hz).
domain:
  name: intersection
  options:
    remove: 2        # π-fuzz: remove 2 other cars
fuzz:
  pairs: 500         # paper: 500 pairs for intersection
  ct: 1.0            # not in π-fuzz: nearest states are ~0.6 apart (median) in the flattened
                     # 105-D observation; 1.0 keeps the more distinct third
  fmb: 4             # not in π-fuzz: episodes last 13 steps, so short walks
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
