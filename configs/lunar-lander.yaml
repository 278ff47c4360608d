# lunar-lander: Gymnasium LunarLander-v3, discrete actions, raw 8-D observation.
domain:
  name: lunar-lander
  options: {}
fuzz:
  pairs: 1000        # paper: 1000 pairs for lunar-lander
  ct: 0.65           # π-fuzz's lunar setting
  fmb: 25            # π-fuzz's lunar setting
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
