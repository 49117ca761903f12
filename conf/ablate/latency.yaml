# @package _global_
# ablate=latency: no perception latency and no action latency
ablation: latency
env:
  uav:
    action_latency: 0
sensing:
  latency: 0
