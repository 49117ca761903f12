# @package _global_
# zoo=td3_pendulum: experiment=zoo_td3_pendulum (conf/zoo/README.md)
defaults:
  - /experiment/zoo_td3_pendulum
