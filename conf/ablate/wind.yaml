# @package _global_
# ablate=wind: still air (no mean wind, no gusts)
ablation: wind
env:
  wind:
    mean: [0.0, 0.0]
    gust_std: 0.0
