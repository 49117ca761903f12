# Seed nisd_yolov8_nis_dddqn_uav_mot, Table 4: 10 objects of 100 x 100 px at 10 px/frame, 20% occlusion, 100 frames.
# An image-plane scene (envs/mot_scene.py) for task=mot; targets leave the view and new ones enter.
defaults: [/schema/scene/mot@_here_, _self_]   # scene.mot: envs.mot_scene.MOTSceneConfig keys (checked by tracking_rl.experiment.validate.validate)
name: table4
mot:
  width: 1280
  height: 720
  frames: 100
  num_targets: 10
  size_px: [100, 100]
  speed_px: 10
  turn_std_deg: 3.0
  gt_min_visible: 0.1
  occluders:               # static rectangles; with the border, ~20% of in-view target-frames are < 50% visible
    count: 4
    size_px: [[100, 200], [100, 200]]
