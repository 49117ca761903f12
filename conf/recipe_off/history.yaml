# @package _global_
# recipe_off=history: no last steps in the observation (task.history=0)
ablation: history
task:
  history: 0
