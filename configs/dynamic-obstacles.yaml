# dynamic-obstacles: MiniGrid Dynamic-Obstacles 6x6, fixed start (MiniGrid-Dynamic-Obstacles-6x6-v0,
# 3 balls), chosen as learnable by PPO on a laptop.
# What this config reaches, with commands: docs/results/dynamic-obstacles.md
domain:
  name: dynamic-obstacles
  options:
    size: 6
    random_start: false
    remove: 1        # balls removed by the relaxation
fuzz:
  pairs: 500         # the paper's pool size for dynamic-obstacles
  ct: 1.0            # not in π-fuzz: about one ball or wall entering or leaving the view
  fmb: 10            # not in π-fuzz: a 6x6 room is crossed in about 8 moves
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
  iterations: 60       # L: 60 x 2048 = 123k env steps, minutes on 2 cores
  test_frequency: 0.1  # f: a test every L·f = 6 iterations, 10 a run (the paper's 0.02 is for longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 10
  env_runners: 1
  envs_per_env_runner: 8 # 8 sub-envs x 256 steps fill one 2048-step batch
  model:
    fcnet_hiddens: [64, 64]  # a 64x64 MLP (RLlib's default is 256x256)
  hyperparameters:     # PPO settings chosen for this task (no external reference); lr and entropy_coeff say why
    train_batch_size_per_learner: 2048
    minibatch_size: 256
    num_epochs: 8
    lr: [[0, 0.0005], [123000, 0.00001]]   # linear decay over the run: with a constant lr the greedy policy can collapse late
    gamma: 0.99
    lambda_: 0.95
    entropy_coeff: 0.05   # with 0.01 PPO settles on turning in place (no collision, no goal)
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
