# @package _global_
# ablate=attitude_lag: the attitude follows its set point at once (env.uav.attitude_tau = 0)
ablation: attitude_lag
env:
  uav:
    attitude_tau: 0.0
