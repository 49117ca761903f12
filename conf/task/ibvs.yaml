# Image-based visual servoing (seed drl_ibvs_uav_ddpg_td3_per): keep one ground target centred.
name: ibvs
desired_area_frac: 0.02        # desired box area A_d as a fraction of the image (e_a = sqrt(A / A_d) - 1)
action_levels: [5, 5, 3]       # DQN family: velocity grid per axis (vx, vy, vz) -> 75 actions
lost_reward: -100.0            # and the episode ends when the target's centre leaves the image
reward:                        # eq. (9) weights
  w1: 1.0
  w2: 0.1
  w3: 0.5
  w4: 0.05
  w5: 0.05
