# @package _global_
# zoo=ddpg_pendulum: experiment=zoo_ddpg_pendulum (conf/zoo/README.md)
defaults:
  - /experiment/zoo_ddpg_pendulum
