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
#   standard, seed 0: 227 last test, >= 200 in the 9 tests from 655k steps on (peak 250) / 141.
#   standard, seed 1: 246 last test, >= 200 in the 6 tests from 852k steps on (peak 256) / 122.
#   standard, seed 2: 230 last test, >= 200 in 7 of the 11 tests from 524k steps on (135 at worst) / 135.
#   standard, seed 3: 251 last test, >= 200 in the 10 tests from 590k steps on (peak 262) / 140.
#   standard, seed 4: 232 last test, >= 200 in the 4 tests from 983k steps on (peak 237) / 122.
#   guided, seed 0:   177 last test, <= 54 before it / 123.
#   guided, seed 1:   -15 last test, never above 0 / 111: the greedy lander hovers (20 of 20 episodes reach the
#     1000-step limit).
#   guided, seed 2:   42 last test, -5.9 at best before it / 115 (14 of 20 episodes at the limit).
#   guided, seed 3:   5 last test, never above 5 / 86 (20 of 20 at the limit).
#   guided, seed 4:   114 last test, 27 at best before it / 100 (4 of 20 at the limit).
#   guided on a pool fuzzed with standard seed 0's final policy (`pifuzz fuzz ... --policy CHECKPOINT`):
#     seed 0 -15 last test (hovers) / 98; seed 1 225 last test, 79 the test before / 126.
#   guided, seed 0, 140 iterations (2.29M steps; iterations: 140, checkpoint_every: 14): hovered to 1.6M steps,
#     then 244, 243, 238, 260, 241 from 1.72M on, 147 last test / 119.
#   guided, seed 1, 140 iterations: past 0 from 1.03M steps, 184 last test (its peak), never 200 / 116.
# The standard greedy policy solves it (200) at all five seeds; guided runs, which start about a third of their
# episodes at bug states (short, lost episodes; see the README's "Training"), hover: none of the five seeds
# reached 200 in 1.18M steps (one of the two runs on the policy-fuzzed pool did, at its last test).
# Before grad_clip and vf_loss_coeff (an earlier session): standard seed 0 183 last test (>= 195 in 11 of 12
# tests from 459k on), guided seeds 0 and 1 130 and 223.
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
    grad_clip: 0.5          # Stable-Baselines3's max_grad_norm (global norm), which rl-zoo's setting keeps
    vf_loss_coeff: 0.5      # Stable-Baselines3's vf_coef
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
