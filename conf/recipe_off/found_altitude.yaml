# @package _global_
# recipe_off=found_altitude: the observation loses the found flag and the altimeter (what the laws read besides the errors)
ablation: found_altitude
task:
  state_found: false
  state_altitude: false
