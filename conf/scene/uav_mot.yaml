# scene=uav_mot: the seed's Table 4 scene (scene=table4: 10 objects of 100 x 100 px at 10 px/frame, 100 frames,
# 1280 x 720) as a UAV's detector sees it, for task=mot. Its detector misses a target for many frames in a row:
# per-target miss bursts (scene.mot.burst, a Gilbert-Elliott chain per target: tracking_rl/mot/detections.py) put
# 10 % of a target's frames in the bad state, in runs of 8 frames on average (the schema's burst.mean_length):
# - 8 frames are about 0.3 s of 25-30 fps UAV video (VisDrone, UAVDT), the time a small target stays hard to see
#   through an aspect change, a manoeuvre's motion blur or a compression artefact; they are well within ByteTrack's
#   30-frame track buffer (task.baseline.max_time_lost), so a tracker that coasts can bridge a burst and one that
#   ends its tracks early loses the identity: the decision the agent learns;
# - 10 % nearly doubles the misses of a fully visible target (1 - 0.9 * 0.9 = 19 % at task.detector.p_detect 0.9,
#   against table4's 10 %), one burst every 1 / p + 1 / r = 80 frames per target, and leaves most frames detected.
# Still to come (issue 28, item 2): the camera's ego-motion (the image moving with the UAV).
defaults: [/schema/scene/mot@_here_, _self_]   # scene.mot: tracking_rl/core/schema.py (MOTSceneParams, scene=table4's)
name: uav_mot
mot:
  burst:
    miss_rate: 0.1
