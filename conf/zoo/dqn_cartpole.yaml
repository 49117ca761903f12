# @package _global_
# zoo=dqn_cartpole: experiment=zoo_dqn_cartpole (conf/zoo/README.md)
defaults:
  - /experiment/zoo_dqn_cartpole
