# @package _global_
# The disturbance ablation, the classical side: the pid and ibvs laws with the preset's tuned gains, each of
# the preset's disturbances switched off in turn (ablate=, conf/ablate/), on the same 50 held-out episodes as
# experiment=ibvs_ablation and into the same folder (experiment=ibvs_laws gives the "nothing off" rows).
# python -m tracking_rl.evaluate -m experiment=ibvs_ablation_laws preset=realistic
eval:
  episodes: 50
hydra:
  sweep:
    dir: outputs/sweeps/ibvs_ablation_${preset}/laws_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${policy}_${ablation}
  sweeper:
    params:
      policy: pid,ibvs
      ablate: quadrotor,attitude_lag,body_camera,wind,latency,dropout,attitude_noise
report:
  group_by: [preset, policy|algo.name, ablation]
