# @package _global_
# The controller comparison, the learning side: DDPG, TD3, PER-DDPG and DDDQN, each with its settings tuned
# on this preset (conf/tuned/ibvs_<algo>_<buffer>_<preset>.yaml, from experiment=tune_<algo>; the report's `tuned` column says
# which), seeds 0, 1, 2, scored on 50 held-out episodes. The classical laws run on the same episodes with
# experiment=ibvs_laws into the same folder, and one report covers both:
# python -m tracking_rl.train -m experiment=ibvs_algos preset=realistic
# python -m tracking_rl.evaluate -m experiment=ibvs_laws preset=realistic
# python -m tracking_rl.report experiment=ibvs_algos report.dir=outputs/sweeps/ibvs_algos_realistic   (its group_by and reference)
defaults:
  - override /hydra/launcher: parallel   # 2 jobs at a time (2 cores)
eval:
  episodes: 50
collector:
  total_frames: 200_000
hydra:
  sweep:
    dir: outputs/sweeps/ibvs_algos_${preset}/agents_${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      algo: ddpg,td3,per_ddpg,dddqn
      seed: 0,1,2
report:
  group_by: [preset, policy|algo.name, tuned]
  reference:  # what seed drl_ibvs_uav_ddpg_td3_per reports (Gazebo, a walking human, Figs. 3-5, read off its plots)
    key: policy|algo.name
    title: seed reports (convergence of the normalised error)
    values:
      per_ddpg: "fastest: x settled by about 4 s, y by about 3 s"
      td3: "x settled after about 9 s, y at 0.02 after 9 s"
      ddpg: "slowest: x after about 9 s, y not by 9 s"
