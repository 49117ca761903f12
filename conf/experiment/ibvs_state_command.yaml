# @package _global_
# One explanation for the agents' loss on realistic put to the test: their observation (eq. 8, and the
# attitude estimate) says nothing of the command the autopilot is still executing, under an attitude lag and a frame
# of latency. task.state_command=true appends it (tracking_rl/transforms/ibvs_state.py). TD3 and DDDQN (the best
# two agents of experiment=ibvs_algos on realistic), their settings tuned without it (conf/tuned/), seeds 0, 1, 2,
# the same budget and 50 held-out episodes as experiment=ibvs_algos, whose rows are the baseline:
# python -m tracking_rl.train -m experiment=ibvs_state_command preset=realistic
# python -m tracking_rl.report experiment=ibvs_state_command report.dir=outputs/sweeps/ibvs_state_command_realistic
defaults:
  - override /hydra/launcher: parallel   # 2 jobs at a time (2 cores)
task:
  state_command: true
eval:
  episodes: 50
collector:
  total_frames: 200_000
hydra:
  sweep:
    dir: outputs/sweeps/ibvs_state_command_${preset}/agents_${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      algo: td3,dddqn
      seed: 0,1,2
report:
  group_by: [preset, policy|algo.name, tuned, task.state_command]
