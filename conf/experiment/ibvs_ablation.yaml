# @package _global_
# The disturbance ablation, the learning side: DDDQN (the best agent of the realistic tuning studies; algo=
# picks another) trained with its tuned settings, each of the preset's disturbances switched off in turn (ablate=,
# conf/ablate/), seeds 0, 1, 2, on the same 50 held-out episodes and budget as experiment=ibvs_algos, whose rows are
# the "nothing off" baseline. The laws' counterpart: experiment=ibvs_ablation_laws, into the same folder.
# python -m tracking_rl.train -m experiment=ibvs_ablation preset=realistic
# python -m tracking_rl.evaluate -m experiment=ibvs_ablation_laws preset=realistic
# python -m tracking_rl.report report.dir=outputs/sweeps/ibvs_ablation_realistic 'report.group_by=[preset,policy|algo.name,ablation]'
defaults:
  - override /algo: dddqn
  - override /hydra/launcher: parallel   # 2 jobs at a time (2 cores)
eval:
  episodes: 50
collector:
  total_frames: 200_000
hydra:
  sweep:
    dir: outputs/sweeps/ibvs_ablation_${preset}/agents_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${algo.name}_${ablation}_seed${seed}
  sweeper:
    params:
      ablate: quadrotor,attitude_lag,body_camera,wind,latency,dropout,attitude_noise
      seed: 0,1,2
report:
  group_by: [preset, policy|algo.name, ablation]
