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
# Measured here (seed 0, the 200-pair pool, 2 cores, tests included), 100 iterations = 400k env steps:
#   standard: ordinary-start return 75 (mean of the last 100 training episodes), greedy expected reward
#             180 (last test).  guided: 112 and 168.  Not solved (200) in this budget; see the README.
train:
  algorithm: PPO
  iterations: 100      # L: 400k env steps
  test_frequency: 0.05 # f: a test every L·f = 5 iterations (paper: 0.02 over longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 10
  env_runners: 1
  envs_per_env_runner: 4
  model: {}            # RLlib's default MLP (256x256)
  hyperparameters:
    train_batch_size_per_learner: 4000
    minibatch_size: 128
    num_epochs: 6
    lr: 0.0003
    gamma: 0.99
    lambda_: 0.98
    entropy_coeff: 0.01
    vf_clip_param: 1000.0   # RLlib's default 10 clips value targets of LunarLander's scale (returns in the hundreds)
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
