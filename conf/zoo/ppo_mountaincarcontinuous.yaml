# @package _global_
# zoo=ppo_mountaincarcontinuous: experiment=zoo_ppo_mountaincarcontinuous (conf/zoo/README.md)
defaults:
  - /experiment/zoo_ppo_mountaincarcontinuous
