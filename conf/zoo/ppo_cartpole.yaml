# @package _global_
# zoo=ppo_cartpole: experiment=zoo_ppo_cartpole (conf/zoo/README.md)
defaults:
  - /experiment/zoo_ppo_cartpole
