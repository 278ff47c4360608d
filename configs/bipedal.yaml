# bipedal: Gymnasium BipedalWalker-v3 (normal terrain), continuous actions, raw 24-D observation.
domain:
  name: bipedal
  options:
    roughness: 0.7   # π-fuzz: relaxed terrain damping 0.7 against the default 0.8
fuzz:
  pairs: 1000        # paper: 1000 pairs for bipedal
  ct: 2.0            # π-fuzz's bipedal setting
  fmb: 25            # π-fuzz's bipedal setting
  p_seed: 0.8
  p_policy: 0.2
seed: 0
