# @package _global_
# Multi-object tracking (seed nisd_yolov8_nis_dddqn_uav_mot): a DQN-family agent makes the track life-cycle
# decisions ByteTrack hard-codes (tracking_rl/tracking/policy.py). One environment step = one decision.
# Sequences: the simulator (scene=table4 | mot_crowd | uav_mot, detections from task.detector) or, with data=<format>
# data.root=PATH, a data set on disk (its det.txt or a detector over its frames; its ground truth for the reward).
# (global package so that it can pick its scene and a DQN-family algo; scene=mot_crowd or algo=dqn on the command
# line still win)
defaults:
  - /schema/task/mot@task      # keys and defaults (detector noise, association, rewards, fusion, baseline): tracking_rl/core/schema.py (MOTTask)
  - override /scene: table4
  - override /algo: dddqn
  - _self_
objective: HOTA       # the eval.json key validation selects by and sweepers maximise (an experiment may pick another)
task:
  name: mot
  _target_: tracking_rl.tasks.mot.MOTTask
