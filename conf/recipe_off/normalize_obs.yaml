# @package _global_
# recipe_off=normalize_obs: the networks read the raw observation (no running statistics)
ablation: normalize_obs
algo:
  normalize_obs: false
