# acrobot: Gymnasium's Acrobot-v1 with a goal line a relaxation lowers (acrobot.py; docs/your-domain.md).
domain:
  name: acrobot.py:Acrobot  # a plugin: this folder's acrobot.py (running pifuzz with this config imports it)
  options:
    lowest_goal: 0.6   # relaxed lines are drawn from U(0.6, 1.0)
fuzz:
  pairs: 100
  ct: 0.5            # observations are cos/sin of the angles and the velocities; 0.5 keeps visibly new poses
  fmb: 25            # π-fuzz's setting for its continuous-control tasks
  p_seed: 0.8
  p_policy: 0.2
oracle:
  runs: 1            # N: without torque noise every run from a state is the same
  batch: 64
  workers: null
  num_cpus: 1
  resources: {}
  reset_episodes: 20
train:
  algorithm: PPO
  iterations: 20       # L: 20 x 4000 = 80k env steps
  test_frequency: 0.25 # f: a test every 5 iterations
  alpha: 0.5           # α (paper)
  window: 100
  starts_batch: 256
  checkpoint_every: 10
  env_runners: 1
  envs_per_env_runner: 4
  model:
    fcnet_hiddens: [64, 64]
  hyperparameters:     # RLlib's PPO defaults, with a batch that holds several 500-step episodes
    train_batch_size_per_learner: 4000
    minibatch_size: 128
    num_epochs: 10
    lr: 0.0005
    gamma: 0.99
  pool: null
seed: 0
