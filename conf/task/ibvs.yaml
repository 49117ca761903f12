# Image-based visual servoing (seed drl_ibvs_uav_ddpg_td3_per): keep one ground target centred.
defaults: [/schema/task/ibvs@_here_, _self_]  # keys and defaults (desired area, action grid, eq. 9 weights): tracking_rl/core/schema.py (IBVSTask)
name: ibvs
_target_: tracking_rl.tasks.ibvs.IBVSTask
