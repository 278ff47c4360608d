# lunar-lander: Gymnasium LunarLander-v3, discrete actions, raw 8-D observation.
# What this config reaches, with commands: docs/results/lunar-lander.md
domain:
  name: lunar-lander
  options: {}
fuzz:
  pairs: 1000        # the paper's pool size for lunar-lander
  ct: 0.65           # π-fuzz's lunar setting
  fmb: 25            # π-fuzz's lunar setting
  p_seed: 0.8
  p_policy: 0.2
  solvable_fmb: 60   # --search solvable only: walks of up to 59 actions, half of them the heuristic's
                     # (p_reference 0.5), reach novel states it recovers from (docs/performance.md)
oracle:
  runs: 5            # N (the paper gives none)
  batch: 64          # live episodes per worker
  workers: null      # as many as the cluster's free CPUs hold
  num_cpus: 1
  resources: {}      # e.g. {oracle: 1} to place workers on nodes offering that resource
  reset_episodes: 20 # episodes from ordinary resets, for the expected reward
train:
  algorithm: PPO
  iterations: 72       # L: 72 x 16384 = 1.18M env steps
  test_frequency: 0.05 # f: a test every L·f = 4 iterations, 18 a run (the paper's 0.02 is for longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 12 # 6 checkpoints a run
  env_runners: 1
  envs_per_env_runner: 16 # rl-baselines3-zoo's 16 envs
  model:               # rl-baselines3-zoo's LunarLander PPO: 64x64 tanh
    fcnet_hiddens: [64, 64]
    fcnet_activation: tanh
  hyperparameters:     # rl-baselines3-zoo's LunarLander PPO (16 envs x 1024 steps, minibatch 64, 4 epochs)
    train_batch_size_per_learner: 16384
    minibatch_size: 64
    num_epochs: 4
    lr: 0.0003
    gamma: 0.999
    lambda_: 0.98
    entropy_coeff: 0.01
    clip_param: 0.2
    use_kl_loss: false      # SB3's PPO has no KL penalty (RLlib's default adds one)
    vf_clip_param: 1000.0   # RLlib's default 10 clips value targets of LunarLander's scale (returns in the hundreds)
    grad_clip: 0.5          # Stable-Baselines3's max_grad_norm (global norm), which rl-baselines3-zoo's setting keeps
    vf_loss_coeff: 0.5      # Stable-Baselines3's vf_coef
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
