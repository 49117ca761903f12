# @package _global_
# task=mot algo=dddqn preset=ideal: the IBVS task's tuned settings. No study has tuned dddqn on task=mot; the mot results
# of docs/ were trained with these, and this file keeps their commands as they ran. Delete it (or pass ~tuned) for
# the algorithm's own defaults.
defaults:
  - ibvs_dddqn_uniform_ideal
