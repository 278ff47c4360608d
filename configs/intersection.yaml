# intersection: highway-env intersection-v0 (default config: 15 observed vehicles x 7 features,
# 3 target speeds, 13 s episodes at 1 Hz).
# What this config reaches, with commands: docs/results/intersection.md (not learned: no better
# than always FASTER; docs/findings.md on what there is to learn).
domain:
  name: intersection
  options:
    remove: 2        # π-fuzz: remove 2 other cars
    sim: batched     # highway-env's intersection as NumPy arrays, bit for bit the same (docs/method.md)
fuzz:
  pairs: 500         # the paper's pool size for intersection
  ct: 1.0            # not in π-fuzz: nearest states are ~0.6 apart (median) in the flattened
                     # 105-D observation; 1.0 keeps the more distinct third
  fmb: 4             # not in π-fuzz: episodes last 13 steps, so short walks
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
  iterations: 100      # L: 51k env steps (HighwayEnv script: 50k)
  test_frequency: 0.1  # f: a test every L·f = 10 iterations, 10 a run (the paper's 0.02 is for longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 10
  env_runners: 1
  envs_per_env_runner: 4
  model:
    fcnet_hiddens: [128, 128]  # a 128x128 MLP (RLlib's default is 256x256)
  hyperparameters:     # HighwayEnv's SB3 PPO script, in RLlib's terms
    train_batch_size_per_learner: 512
    minibatch_size: 64
    num_epochs: 10
    lr: 0.0005
    gamma: 0.8
    lambda_: 0.95
    entropy_coeff: 0.0
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
