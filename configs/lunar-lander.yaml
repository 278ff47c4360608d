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
# Measured here (the 200-pair pool: `pifuzz fuzz --config configs/lunar-lander.yaml --pairs 200 --seed 0
# --workers 2`; 2 cores, tests included; `pifuzz train --config configs/lunar-lander.yaml --mode M --seed S
# --pool POOL`), 72 iterations = 1.18M env steps, greedy expected reward over 20 ordinary episodes (the
# oracle's test) / stochastic ordinary-start return:
#   standard, seed 0: 183 last test, >= 195 in 11 of the 12 tests from 459k steps on (peak 232) / 127.
#   guided, seed 0:   130 last test, peak 174 at 786k steps, never 200 / 125.
#   guided, seed 1:   223 last test, >= 200 in the last 2 tests and at 721k (212) / 103.
#   (Before checkpoints kept the test in flight, an earlier session, guided seed 0 gave 218 last test,
#   >= 200 in the last 3 tests from 1.05M steps on (peak 231) / 126.)
# The greedy policy solves it (200) at the end of the standard run and of one of the two guided ones; the
# greedy score swings by up to about 200 from one test to the next, and the stochastic training return stays lower.
train:
  algorithm: PPO
  iterations: 72       # L: 72 x 16384 = 1.18M env steps
  test_frequency: 0.05 # f: a test every L·f = 4 iterations (paper: 0.02 over longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 12
  env_runners: 1
  envs_per_env_runner: 16
  model:               # rl-zoo's LunarLander PPO: 64x64 tanh
    fcnet_hiddens: [64, 64]
    fcnet_activation: tanh
  hyperparameters:     # rl-zoo's LunarLander PPO (16 envs x 1024 steps, minibatch 64, 4 epochs)
    train_batch_size_per_learner: 16384
    minibatch_size: 64
    num_epochs: 4
    lr: 0.0003
    gamma: 0.999
    lambda_: 0.98
    entropy_coeff: 0.01
    clip_param: 0.2
    use_kl_loss: false
    vf_clip_param: 1000.0   # RLlib's default 10 clips value targets of LunarLander's scale (returns in the hundreds)
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
