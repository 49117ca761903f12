# One target (constant velocity or constant acceleration, 0.5-1.5 m/s) and three table-top discs on its path.
targets:
  num: 1
  motion: mixed
  speed: [0.5, 1.5]
  speed_max: 3.0
  acc_max: 0.3
  turn_rate_max: 0.3
  turn_prob: 0.02
  length: [3.5, 4.5]
  width: [1.6, 2.0]
  num_classes: 1
  arena_half: 200.0
occluders:
  num: 3
  radius: [0.8, 1.4]       # m
  height: [2.0, 2.8]       # m, below uav.z_min = 3 (checked): tall enough that an offset view can see past them
  placement: path          # on the target's initial motion, t in path_time seconds ahead
  path_time: [2.0, 13.0]
  lateral: 0.5             # sideways offset, in radii
  spread: 10.0             # placement=uniform: half-size of the square around the target (m)
  clear_at_reset: true     # no disc hides the target at reset
