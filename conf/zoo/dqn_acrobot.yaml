# @package _global_
# zoo=dqn_acrobot: experiment=zoo_dqn_acrobot (conf/zoo/README.md)
defaults:
  - /experiment/zoo_dqn_acrobot
