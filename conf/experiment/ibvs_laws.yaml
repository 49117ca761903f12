# @package _global_
# The controller comparison, the classical side: the pid and ibvs laws with this preset's tuned gains
# (controller.* in conf/preset/), on the same 50 held-out episodes as experiment=ibvs_algos and into the same folder.
# python -m tracking_rl.evaluate -m experiment=ibvs_laws preset=realistic
tuned: null   # a law's gains are controller.*: the conf/tuned/ file of the default algo= (td3) does not apply
eval:
  episodes: 50
hydra:
  sweep:
    dir: outputs/sweeps/ibvs_algos_${preset}/laws_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${policy}
  sweeper:
    params:
      policy: pid,ibvs
report:
  group_by: [preset, policy|algo.name, tuned]
