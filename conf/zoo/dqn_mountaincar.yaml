# @package _global_
# zoo=dqn_mountaincar: experiment=zoo_dqn_mountaincar (conf/zoo/README.md)
defaults:
  - /experiment/zoo_dqn_mountaincar
