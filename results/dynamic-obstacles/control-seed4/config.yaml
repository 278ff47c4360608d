domain:
  name: dynamic-obstacles
  options:
    size: 6
    random_start: false
    remove: 1
fuzz:
  pairs: 500
  ct: 1.0
  fmb: 10
  p_seed: 0.8
  p_policy: 0.2
  workers: 1
  guard: false
  solvable_by: null
  solvable_runs: 3
  search: plain
  p_reference: 0.5
  solvable_fmb: null
  seconds: null
  stall_iterations: 100000
oracle:
  runs: 5
  discount: 1.0
  greedy: true
  early_exit: true
  verdict: return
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
  iterations: 60
  test_frequency: 0.1
  alpha: 0.5
  window: 100
  pstar_normalisation: paper
  starts_batch: 256
  checkpoint_every: 10
  max_empty_iterations: 100
  env_runners: 1
  envs_per_env_runner: 8
  model:
    fcnet_hiddens:
    - 64
    - 64
  mean_std_filter: false
  ego_attention: null
  hyperparameters:
    train_batch_size_per_learner: 2048
    minibatch_size: 256
    num_epochs: 8
    lr:
    - - 0
      - 0.0005
    - - 123000
      - 1.0e-05
    gamma: 0.99
    lambda_: 0.95
    entropy_coeff: 0.05
  pool: pool.parquet
seed: 4
