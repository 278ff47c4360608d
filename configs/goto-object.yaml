# goto-object: MiniGrid GoToObject 6x6 with 2 objects (MiniGrid-GoToObject-6x6-N2-v0),
# chosen as the registered size that DQN learns on a laptop; DQN in the paper.
domain:
  name: goto-object
  options:
    size: 6
    num_objs: 2
    remove: 1        # distractors removed by the relaxation
fuzz:
  pairs: 500         # paper: 500 pairs for goto-object
  ct: 1.0            # not in π-fuzz: observations are discrete; 1.0 is about one object
                     # appearing or leaving the view, so a kept state shows something new
  fmb: 10            # not in π-fuzz: episodes are short (random play ends in ~7 steps)
  p_seed: 0.8
  p_policy: 0.2
oracle:
  runs: 5            # N paired runs per pair (the paper gives no N)
  batch: 64          # live episodes per worker
  workers: null      # default: as many as the free CPUs of the Ray cluster hold
  num_cpus: 1
  resources: {}      # e.g. {oracle: 1} to place workers on nodes offering that resource
  reset_episodes: 20 # episodes from ordinary resets, for the expected reward
seed: 0
