# @package _global_
# zoo=td3_mountaincarcontinuous: experiment=zoo_td3_mountaincarcontinuous (conf/zoo/README.md)
defaults:
  - /experiment/zoo_td3_mountaincarcontinuous
