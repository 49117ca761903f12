# @package _global_
# preset=hard: realistic, stronger. A fresh breeze of 3.6 m/s mean (Beaufort 3) with 1.5 m/s gusts; two steps of
# latency (one frame of perception latency, one step before a command reaches the autopilot); longer dropout
# bursts (10% of frames lost, 5 frames a burst); a manoeuvring target (scene=manoeuvring: faster, turning more
# often and more sharply, and stopping for 1.5 s on average about every 5 s of motion). The agents observe what they
# observe on realistic (its task.state_* switches).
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
controller:  # tuned on this preset's validation episodes (12 Optuna trials each)
  ibvs:
    # python -m tracking_rl.evaluate -m experiment=tune_ibvs preset=hard  -> validation mean_return 23.86 (retuned after the target stops: the same trial wins)
    gain: 0.329
  pid:
    # python -m tracking_rl.evaluate -m experiment=tune_pid preset=hard  -> validation mean_return -58.49 (retuned after the target stops: the same trial wins)
    x: {kp: 0.0104, ki: 0.119, kd: 0.149}
    'y': {kp: 0.0104, ki: 0.119, kd: 0.149}
    z: {kp: 0.813, ki: 0.0, kd: 0.0}
    i_limit: 0.995
preset: hard
