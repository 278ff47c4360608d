# intersection: highway-env intersection-v0 (default config: 15 observed vehicles x 7 features,
# 3 target speeds, 13 s episodes at 1 Hz).
domain:
  name: intersection
  options:
    remove: 2        # π-fuzz: remove 2 other cars
fuzz:
  pairs: 500         # paper: 500 pairs for intersection
  ct: 1.0            # not in π-fuzz: nearest states are ~0.6 apart (median) in the flattened
                     # 105-D observation; 1.0 keeps the more distinct third
  fmb: 4             # not in π-fuzz: episodes last 13 steps, so short walks
  p_seed: 0.8
  p_policy: 0.2
oracle:
  runs: 5            # N paired runs per pair (the paper gives no N)
  batch: 64          # live episodes per worker
  workers: null      # default: as many as the free CPUs of the Ray cluster hold
  num_cpus: 1
  resources: {}      # e.g. {oracle: 1} to place workers on nodes offering that resource
  reset_episodes: 20 # episodes from ordinary resets, for the expected reward
# Measured here only without tests: `python benchmarks/learning_curve.py --config configs/intersection.yaml
# --iterations 100 --every 10 [--set KEY=VALUE]` (seed 0; the greedy policy scored every 10 iterations over
# 30 episodes, env seeds 1000-1029). For scale, on those seeds (an earlier session): always "idle" or
# always "faster" 4.39 (15 of 30 crash), uniform random actions 0.95, always "slower" 0.0. Not learned:
#   this config, 50 iterations (23k env steps; before sampling lost its timeout, 2.5k steps were dropped
#     under load): greedy 4.26, 3.97, 3.99, 3.89, 3.91 (15-16 crashes of 30);
#   gamma 0.95, 100 iterations (51k env steps, the HighwayEnv script's budget; 72 min): greedy 3.06-3.90,
#     3.52 at the end (17 crashes);
#   gamma 0.99 and 256x256, 100 iterations (51k env steps; 70 min): greedy 3.39-4.36, 4.23 at the end
#     (15 crashes).
#   ego-relative coordinates and cars behind observed, no KL penalty, value loss
#     unclipped (--set domain.options.absolute=false domain.options.see_behind=true
#     train.hyperparameters.use_kl_loss=false train.hyperparameters.vf_clip_param=1000000), stopped at
#     45 iterations (23k env steps): greedy 4.39, 4.19, 4.11, 3.91 at 5k-20.5k (15-16 crashes).
#   the same with 2 env runners (--set ... train.env_runners=2 train.envs_per_env_runner=2; about 21 s an
#     iteration), stopped at 80 of 200 iterations (41k env steps): greedy 4.26, 4.29, 3.90, 4.00 (15-16 crashes);
#   the same with the ego-attention encoder (... 'train.ego_attention={"features": 7}'
#     train.model.fcnet_hiddens=[64,64] train.model.head_fcnet_hiddens=[64]), stopped at 126 iterations
#     (65k env steps): greedy 4.39 at 10k-41k and 61k (exactly always FASTER), 4.28 at 51k (13 crashes).
#   In these two runs RLlib's stochastic training return swung between 2.5 and 6.2 from iteration to
#     iteration (mean 4.2 MLP, 4.4 attention; other env seeds, about 70 episodes an iteration). On the scoring
#     seeds the sampled policy does worse than the greedy one: this config with 2 env runners, 40 iterations,
#     `--stochastic`: greedy 4.08, 4.51, 3.83, 3.73, sampled 3.12, 4.05, 3.60, 3.43 at 5k-20.5k env steps.
#   DQN with the ego-attention encoder (an earlier session), as rl-agents trains it on intersection-v0 (gamma
#     0.95, double Q, batch 64, one update per env step, target every 512 steps, replay 15k, epsilon 1 -> 0.05 with tau
#     15k approximated piecewise-linearly; --iterations 60 --every 5 --set 'train.algorithm="DQN"'
#     train.env_runners=2 train.envs_per_env_runner=2 'train.ego_attention={"features": 7}'
#     'train.model={"fcnet_hiddens": [64, 64], "head_fcnet_hiddens": [64]}' 'train.hyperparameters={"lr":
#     0.0005, "gamma": 0.95, "train_batch_size_per_learner": 64, "n_step": 1, "double_q": true, "dueling":
#     false, "target_network_update_freq": 512, "num_steps_sampled_before_learning_starts": 1000,
#     "epsilon": [[0, 1.0], [15000, 0.4], [30000, 0.18], [45000, 0.1], [60000, 0.07]],
#     "replay_buffer_config": {"type": "EpisodeReplayBuffer", "capacity": 15000}, "training_intensity": 64}';
#     91 min, about 7000 episodes): greedy 4.39, 4.39, 4.96, 4.85, 4.37, 4.52, 3.98, 5.25, 4.72, 4.52,
#     4.41, 4.15 at 5k-60k env steps (12-16 crashes of 30). rl-agents' runs of this agent move the mean
#     training return from about 2 to about 6 in 4000 episodes (rl-agents issue #112); not reached here.
#   the same DQN setting again, scored over 200 episodes (env seeds 1000-1199; --iterations 60 --every 10
#     --episodes 200, 104 min; run before DQN's replay sampling followed the seed, so it is another run of
#     that setting, not a rerun of the one above): greedy 4.58, 4.63, 4.44, 4.57, 4.39, 4.81 (standard
#     error 0.33-0.34) at 10k-60k env steps (78-95 crashes of 200). Always FASTER scores 4.47 ± 0.34 with
#     101 crashes of 200 on those seeds (--constants --episodes 200). The best, 4.81, is 0.34 above it,
#     less than the difference's standard error (0.47): not learned. Public reports agree that
#     intersection-v0 is hard to learn now: rl-agents #112 (the maintainer suspects a regression from
#     later vehicle-dynamics changes) and HighwayEnv #585 (a user's PPO, 400k steps, "the learning
#     effect was very bad").
# The task has room: the best "SLOWER for k of 0-6 steps, then FASTER" per seed, chosen in hindsight, scores
# 7.84 (3 crashes); one k for all seeds at most 4.39 (`python benchmarks/hindsight_plans.py --config
# configs/intersection.yaml --wait 0 --go 2`). A policy must read from the traffic when to wait.
# But at gamma 0.8 waiting hardly pays: by the return discounted by 0.8 those plans score 3.12 against 2.87
# for going at once (0.99: 7.44 against 4.28; `... --gamma G`). PPO at gamma 0.99 with the ego-attention
# encoder (2 env runners x 4 envs, batch 2048; the README gives the --set) scored greedy 4.39, exactly always
# FASTER, at every score from 10k to 82k env steps. And one wait from the states always FASTER visits pays on
# 6% of them; regressed on the observation, its advantage is never predicted positive (held-out MSE 10.01
# against 10.12 for a constant; `python benchmarks/wait_probe.py --config configs/intersection.yaml --wait 0
# --go 2 --episodes 1000`), nor with each car's exit observed (domain.options.observe_intentions=true: 10.04),
# and PPO as above with the exits observed also scored exactly always FASTER from 10k to 82k env steps. Yet
# from the full state, one step of rollout improvement with a perfect model (fresh future spawns) does leave
# it: 5.36 against 4.47 over env seeds 1000-1199, paired +0.90 ± 0.18, waiting on 1.7% of its steps
# (`python benchmarks/rollout_policy.py --config configs/intersection.yaml --wait 0 --go 2 --rollouts 4
# --episodes 200`). There is a gain to learn, but it lies in rare states that no learner here found.
# highway-env's connected-lane traffic (--set domain.options.neighbour_vehicles_connected_lanes=true, as its
# intersection-v2; in v0 a car does not see a leader past a lane-segment boundary) does not change this:
# always FASTER 4.74 ± 0.34 (98 crashes of 200) against 4.47 ± 0.34 (101; an earlier session), and the
# gamma-0.99 attention PPO above with it scored greedy exactly always FASTER (4.69 ± 0.47 over 100 episodes)
# at all 5 scores from 20.5k to 102.5k env steps, while the rollout policy above still gains +0.77 ± 0.26
# on it (100 episodes).
# highway-env 1.8 to 1.12.2 run the same intersection; older releases are on gym.
# pifuzz train, this config, seed 0, 100-pair pool (`pifuzz fuzz --config configs/intersection.yaml --pairs 100
# --seed 0`), 100 iterations = 51k env steps, 10 tests: greedy expected reward over 20 ordinary episodes 3.61-4.47
# (standard, 3.61 last) and 3.93-4.21 (guided, 4.17 last); not learned in either mode. 2-15 bugs of 100 per test.
train:
  algorithm: PPO
  iterations: 100      # L: 51k env steps (HighwayEnv script: 50k)
  test_frequency: 0.1  # f: a test every L·f iterations (paper: 0.02 over longer runs)
  alpha: 0.5           # α (paper)
  window: 100          # k: returns of the last k ordinary-start episodes
  starts_batch: 256
  checkpoint_every: 10
  env_runners: 1
  envs_per_env_runner: 4
  model:
    fcnet_hiddens: [128, 128]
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
