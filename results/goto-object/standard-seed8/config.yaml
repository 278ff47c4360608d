domain:
  name: goto-object
  options:
    size: 6
    num_objs: 2
    remove: 1
    navigation_only: true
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
  algorithm: DQN
  iterations: 60
  test_frequency: 0.1
  alpha: 0.35
  window: 100
  pstar_normalisation: paper
  starts_batch: 256
  checkpoint_every: 30
  max_empty_iterations: 100
  env_runners: 1
  envs_per_env_runner: 4
  model:
    fcnet_hiddens:
    - 128
    - 128
  mean_std_filter: false
  ego_attention: null
  hyperparameters:
    lr: 0.0001
    gamma: 0.9
    train_batch_size_per_learner: 128
    n_step: 3
    double_q: true
    dueling: true
    target_network_update_freq: 2000
    num_steps_sampled_before_learning_starts: 1000
    epsilon:
    - - 0
      - 1.0
    - - 40000
      - 0.02
    replay_buffer_config:
      type: EpisodeReplayBuffer
      capacity: 100000
  pool: pool.parquet
seed: 8
