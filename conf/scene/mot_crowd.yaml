# 100 targets of about 40 x 40 px on a 1920 x 1080 image (envs/mot_scene.py preset crowd100), task=mot.
defaults: [/schema/scene/mot@_here_, _self_]   # scene.mot: envs.mot_scene.MOTSceneConfig keys (checked by tracking_rl.experiment.validate.validate)
name: mot_crowd
mot:
  width: 1920
  height: 1080
  frames: 100
  num_targets: 100
  size_px: [40, 40]
  size_jitter: 0.2
  speed_px: 8
  turn_std_deg: 3.0
  gt_min_visible: 0.1
  occluders:
    count: 22
    size_px: [[80, 200], [80, 200]]
