# goto-object: MiniGrid GoToObject 6x6 with 2 objects (MiniGrid-GoToObject-6x6-N2-v0),
# chosen as the registered size that DQN learns on a laptop; DQN in the paper.
# What this config reaches, with commands: docs/results/goto-object.md
domain:
  name: goto-object
  options:
    size: 6
    num_objs: 2
    remove: 1        # distractors removed by the relaxation
    navigation_only: true  # left, right, forward, done: toggle ends episodes, pickup/drop do not help
fuzz:
  pairs: 500         # the paper's pool size for goto-object
  ct: 1.0            # not in π-fuzz: observations are discrete; 1.0 is about one object
                     # appearing or leaving the view, so a kept state shows something new
  fmb: 10            # not in π-fuzz: episodes are short (random play ends in ~7 steps)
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
  algorithm: DQN       # as in the paper
  iterations: 60       # L: 60k env steps; the greedy policy gets worse after about 60k
  test_frequency: 0.1  # f: a test every L·f = 6 iterations, 10 a run (the paper's 0.02 is for longer runs)
  alpha: 0.35          # α (paper, goto-object)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 30 # a checkpoint halfway and at the end
  env_runners: 1
  envs_per_env_runner: 4
  model:
    fcnet_hiddens: [128, 128]  # a 128x128 MLP (RLlib's default is 256x256)
  hyperparameters:     # DQN settings chosen for this task (no external reference)
    lr: 0.0001
    gamma: 0.9         # short horizon: the reward comes once, at the goal
    train_batch_size_per_learner: 128
    n_step: 3
    double_q: true
    dueling: true
    target_network_update_freq: 2000
    num_steps_sampled_before_learning_starts: 1000
    epsilon: [[0, 1.0], [40000, 0.02]]
    # uniform replay: with prioritized replay the greedy policy loops to the time limit
    replay_buffer_config: {type: EpisodeReplayBuffer, capacity: 100000}
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
