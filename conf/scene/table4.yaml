# Seed nisd_yolov8_nis_dddqn_uav_mot, Table 4: 10 objects of 100 x 100 px at 10 px/frame, 20% occlusion, 100 frames.
# An image-plane scene (envs/mot_scene.py) for task=mot; targets leave the view and new ones enter.
defaults: [/schema/scene/mot@_here_, _self_]   # scene.mot: tracking_rl/core/schema.py (MOTSceneParams)
name: table4   # scene.mot: the schema's defaults (MOTSceneParams) are this scene's
