# @package _global_
# ablate=quadrotor: the point mass instead of the quadrotor (no tilt, so a body camera stays level too)
ablation: quadrotor
env:
  uav:
    model: point_mass
