# lunar-lander: Gymnasium LunarLander-v3, discrete actions, raw 8-D observation.
domain:
  name: lunar-lander
  options: {}
fuzz:
  pairs: 1000        # paper: 1000 pairs for lunar-lander
  ct: 0.65           # π-fuzz's lunar setting
  fmb: 25            # π-fuzz's lunar setting
  p_seed: 0.8
  p_policy: 0.2
seed: 0
