# 100 targets of about 40 x 40 px on a 1920 x 1080 image (envs/mot_scene.py preset crowd100), task=mot.
defaults: [/schema/scene/mot@_here_, _self_]   # scene.mot: tracking_rl/core/schema.py (MOTSceneParams, scene=table4's)
name: mot_crowd
mot:
  width: 1920
  height: 1080
  num_targets: 100
  size_px: [40, 40]
  size_jitter: 0.2
  speed_px: 8
  occluders:
    count: 22
    size_px: [[80, 200], [80, 200]]
