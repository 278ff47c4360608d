# highway: highway-env highway with highway-fast-v0's settings (3 lanes, 20 vehicles,
# 5 Hz simulation): highway-v0 itself is about 11x slower a step (docs/performance.md).
# What this config reaches, with commands: docs/results/highway.md
domain:
  name: highway
  options:
    remove: 2        # π-fuzz: remove 2 other cars
    sim: batched     # highway-env's highway as NumPy arrays, bit for bit the same (docs/method.md)
fuzz:
  pairs: 1000        # the paper's pool size for highway
  ct: 0.25           # π-fuzz's 3.6 is for its own grid model; our Kinematics observation is
                     # normalised to [-1, 1] and nearest states are ~0.2 apart (median), so 3.6
                     # would keep nothing. 0.25 keeps about the more distinct half.
  fmb: 3             # π-fuzz's highway setting
  p_seed: 0.8
  p_policy: 0.2
oracle:
  runs: 5            # N (the paper gives none)
  batch: 64          # live episodes per worker
  workers: null      # as many as the cluster's free CPUs hold
  num_cpus: 1
  resources: {}      # e.g. {oracle: 1} to place workers on nodes offering that resource
  reset_episodes: 20 # episodes from ordinary resets, for the expected reward
train:
  algorithm: PPO
  iterations: 240     # L: 126k env steps (HighwayEnv script: 20k, at which PPO drives no better than always SLOWER)
  test_frequency: 0.1  # f: a test every L·f = 24 iterations, 10 a run (the paper's 0.02 is for longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 10
  env_runners: 1
  envs_per_env_runner: 16  # one batched simulator of 16 envs a runner (sim: batched)
  model:
    fcnet_hiddens: [256, 256]  # RLlib's default size, stated explicitly
  hyperparameters:     # HighwayEnv's SB3 PPO script, in RLlib's terms, but gamma
    train_batch_size_per_learner: 512
    minibatch_size: 64
    num_epochs: 10
    lr: 0.0005
    gamma: 0.95        # the script's 0.8 values a crash at ~5 steps' reward: PPO then peaks at always SLOWER's score
    lambda_: 0.95
    entropy_coeff: 0.0
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
