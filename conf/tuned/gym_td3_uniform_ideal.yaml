# @package _global_
# task=gym algo=td3 preset=ideal: the IBVS task's tuned settings. No study has tuned td3 on task=gym; the gym results
# of docs/ were trained with these, and this file keeps their commands as they ran. Delete it (or pass ~tuned) for
# the algorithm's own defaults.
defaults:
  - ibvs_td3_uniform_ideal
