# highway: highway-env highway with highway-fast-v0's settings (3 lanes, 20 vehicles,
# 5 Hz simulation): highway-v0 took 415 ms a step here, the fast variant 37 ms (busy machine).
domain:
  name: highway
  options:
    remove: 2        # π-fuzz: remove 2 other cars
fuzz:
  pairs: 1000        # paper: 1000 pairs for highway
  ct: 0.25           # π-fuzz's 3.6 is for its own grid model; our Kinematics observation is
                     # normalised to [-1, 1] and nearest states are ~0.2 apart (median), so 3.6
                     # would keep nothing. 0.25 keeps about the more distinct half.
  fmb: 3             # π-fuzz's highway setting
  p_seed: 0.8
  p_policy: 0.2
oracle:
  runs: 5            # N paired runs per pair (the paper gives no N)
  batch: 64          # live episodes per worker
  workers: null      # default: as many as the free CPUs of the Ray cluster hold
  num_cpus: 1
  resources: {}      # e.g. {oracle: 1} to place workers on nodes offering that resource
  reset_episodes: 20 # episodes from ordinary resets, for the expected reward
# Measured here only without tests: `python benchmarks/learning_curve.py --config configs/highway.yaml
# --iterations 40 --every 10` (seed 0; the greedy policy scored every 10 iterations over 30 episodes, env
# seeds 1000-1029; about 20 min, two runs sharing the cores): greedy 21.88, 21.33, 21.15, 21.45 at 5k-20.5k
# env steps (1-6 crashes of 30). That is barely above a constant policy: on the same seeds (`--constants`),
# always SLOWER scores 21.12 with no crash, always IDLE 12.41 (28 crashes), always FASTER 12.78 (26).
# So it learned to drive slowly, not yet to drive fast (30 is the most). lunar-lander's loss settings
# (use_kl_loss false, vf_clip_param 1e6) did worse here: 13.40-19.41 (11-21 crashes).
# With the ego-attention encoder (--iterations 80 --set train.env_runners=2 train.envs_per_env_runner=2
# 'train.ego_attention={"features": 5}' train.model.fcnet_hiddens=[64,64] train.model.head_fcnet_hiddens=[64]):
# greedy 21.12, 21.12 (always SLOWER), 12.78 (always FASTER), 21.17, 21.54, 21.61, 21.39, 21.43 at 5k-41k env
# steps (0-26 crashes of 30): no better than the MLP at twice its budget. HighwayEnv's maintainer
# on PPO here (issue #441): it "mostly stays alive but does not drive very aggressively".
# With tests (a later session, after the numpy Kinematics observation), on a 100-pair pool, not the
# paper's 1000: `pifuzz fuzz --config configs/highway.yaml --pairs 100 --seed 0 --out POOL` (9 s), then
# `pifuzz train --config configs/highway.yaml --mode M --seed 0 --pool POOL`, both modes at once on the
# 2 cores, about 46 min each. 40 iterations = 20.5k env steps, 10 tests. Greedy expected reward per
# test (20 ordinary episodes), first to last: standard 21.39, 21.16, 19.82, 20.64, 20.37, 19.14, 19.03,
# 18.74, 15.27, 19.33; guided 21.39, 21.16, 21.13, 20.49, 19.98, 20.17, 15.44, 19.22, 20.02, 18.89.
# Bugs per test: standard 24, 24, 18, 18, 19, 29, 20, 35, 33, 34; guided 24, 24, 16, 18, 18, 27, 28,
# 34, 32, 34 (279 bug-state starts). A test of 100 pairs took 204-336 s on one oracle worker (about
# 10k env steps: early exit ran 164-240 of the 500 paired runs), so training mostly waited for it. A
# test of the paper's 1000 pairs would take about ten times that.
train:
  algorithm: PPO
  iterations: 40      # L: 20k env steps (HighwayEnv script: 20k)
  test_frequency: 0.1  # f: a test every L·f iterations (paper: 0.02 over longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 10
  env_runners: 1
  envs_per_env_runner: 4
  model:
    fcnet_hiddens: [256, 256]
  hyperparameters:     # HighwayEnv's SB3 PPO script, in RLlib's terms
    train_batch_size_per_learner: 512
    minibatch_size: 64
    num_epochs: 10
    lr: 0.0005
    gamma: 0.8
    lambda_: 0.95
    entropy_coeff: 0.0
  pool: null           # none: fuzz one with the fuzz section before training
seed: 0
