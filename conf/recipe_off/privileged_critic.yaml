# @package _global_
# recipe_off=privileged_critic: the critic reads the actor's observation only
ablation: privileged_critic
algo:
  privileged_critic: false
