# Occlusion-aware tracking (seed occlusion_avoidance_aerial_tracking_thesis): the IBVS task with occluder discs in
# the scene (scene=occluders), t_occ / time-to-exit / depth as state features and a penalty while the target is hidden.
defaults:
  - ibvs                       # desired_area_frac, action_levels, lost_reward, reward weights
  - _self_
name: occlusion
features: [estimate, t_occ, t_exit, depth]   # any subset: the ablation switches t_occ off
t_occ_formula: exact           # exact (first entry into the disc's shadow) | thesis (eq. 3.5 / eq. 3.10 as written, fixed)
horizon_s: 5.0                 # t_occ and t_exit urgency horizon: 1 - min(t, H) / H
target_extent_m: 2.8           # assumed target size for the depth D = H F / P (the thesis's known-size assumption)
depth_ref: 10.0                # depth feature log(D / depth_ref)
hidden_penalty: 2.0            # subtracted from the IBVS reward on every step the target is hidden
visible_threshold: 0.5         # hidden: less than this fraction of the target in view and unoccluded
kalman:                        # over the back-projected detections (tracking_rl.estimation.kalman)
  model: cv                    # cv | ca
  accel_std: 0.5               # process noise: white acceleration (cv, m/s^2) or jerk (ca, m/s^3)
  meas_std_px: 1.5             # detection centre noise in pixels, scaled by depth / focal
  init_vel_std: 2.0
  init_acc_std: 1.0
