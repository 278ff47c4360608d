domain:
  name: lunar-lander
  options: {}
fuzz:
  pairs: 1000
  ct: 0.65
  fmb: 25
  p_seed: 0.8
  p_policy: 0.2
  workers: 1
  guard: false
  solvable_by: null
  solvable_runs: 3
  search: plain
  p_reference: 0.5
  solvable_fmb: 60
  seconds: null
  stall_iterations: 100000
oracle:
  runs: 5
  discount: 1.0
  greedy: true
  early_exit: true
  verdict: return_solved
  batch: 64
  workers: null
  num_cpus: 1.0
  resources: {}
  start_timeout: 120.0
  reset_episodes: 20
  retries: 3
  stall_timeout_s: 900.0
train:
  algorithm: PPO
  iterations: 72
  test_frequency: 0.05
  alpha: 0.5
  window: 100
  pstar_normalisation: paper
  starts_batch: 256
  checkpoint_every: 12
  max_empty_iterations: 100
  env_runners: 1
  envs_per_env_runner: 16
  model:
    fcnet_hiddens:
    - 64
    - 64
    fcnet_activation: tanh
  mean_std_filter: false
  ego_attention: null
  hyperparameters:
    train_batch_size_per_learner: 16384
    minibatch_size: 64
    num_epochs: 4
    lr: 0.0003
    gamma: 0.999
    lambda_: 0.98
    entropy_coeff: 0.01
    clip_param: 0.2
    use_kl_loss: false
    vf_clip_param: 1000.0
    grad_clip: 0.5
    vf_loss_coeff: 0.5
  pool: pool.parquet
seed: 2
