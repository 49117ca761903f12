# @package _global_
# preset=hard: realistic, stronger. A fresh breeze of 3.6 m/s mean (Beaufort 3) with 1.5 m/s gusts; two steps of
# latency (one frame of perception latency, one step before a command reaches the autopilot); longer dropout
# bursts (10% of frames lost, 5 frames a burst); a manoeuvring target (scene=manoeuvring: faster, turning more
# often and more sharply).
defaults:
  - realistic
  - override /scene: manoeuvring
env:
  uav:
    action_latency: 1
  wind:
    mean: [3.0, 2.0]
    gust_std: 1.5
sensing:
  dropout:
    p_enter: 0.0222
    p_exit: 0.2
preset: hard
