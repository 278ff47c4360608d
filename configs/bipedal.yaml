# bipedal: Gymnasium BipedalWalker-v3 (normal terrain), continuous actions, raw 24-D observation.
# What this config reaches, with commands: docs/results/bipedal.md
domain:
  name: bipedal
  options:
    roughness: 0.7   # π-fuzz: the relaxed terrain's damping (the env's own is 0.8)
fuzz:
  pairs: 1000        # the paper's pool size for bipedal
  ct: 2.0            # π-fuzz's bipedal setting
  fmb: 25            # π-fuzz's bipedal setting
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
  algorithm: PPO       # the paper's learner for bipedal
  iterations: 250      # L: 1M env steps; rl-baselines3-zoo trains 5M, out of reach of a laptop
  test_frequency: 0.02 # f (paper): a test every 5 iterations
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 25 # 10 checkpoints a run
  env_runners: 1
  envs_per_env_runner: 8 # 8 sub-envs x 512 steps fill one 4096-step batch
  model: {}            # RLlib's default MLP (256x256)
  mean_std_filter: true  # rl-baselines3-zoo normalises observations (VecNormalize); RLlib's MeanStdFilter does it here
  hyperparameters:     # rl-baselines3-zoo's BipedalWalker-v3 PPO
    train_batch_size_per_learner: 4096
    minibatch_size: 64
    num_epochs: 10
    lr: 0.0003
    gamma: 0.999
    lambda_: 0.95
    clip_param: 0.18
    entropy_coeff: 0.0
    use_kl_loss: false       # SB3's PPO has no KL penalty (RLlib's default adds one)
    vf_clip_param: 1000000.0 # RLlib clips the squared value error at 10 by default; a fall costs -100
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
