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
# Its camera moves with the UAV (scene.mot.ego, envs/mot_scene.py: a smooth random similarity of the image per
# frame, each velocity AR(1) with the schema's correlation 0.95, a time constant of about 20 frames = 0.7 s), the
# motion of a hovering or slowly moving UAV at 1280 x 720 and 30 fps:
# - drift 2 px/frame per axis (std): 60 px/s, a ground speed of about 1.5 m/s at 40 px/m (a 100 x 100 px target is
#   a 2.5 m car); summed over 100 frames with the correlation it is about 120 px per axis (std), a tenth of the
#   image: as much as a target's own 10 px/frame over a dozen frames, so a constant-velocity prediction that
#   ignores the camera is off by pixels per frame, tens over a burst;
# - roll 0.001 rad/frame: a yaw rate of about 1.7 deg/s (a station-keeping multirotor's heading wander), a few
#   degrees over a sequence, up to 0.7 px/frame at the image corners;
# - zoom 0.0005 per frame in log scale: a 0.6 m/s climb or descent at 40 m altitude, a few % of scale per sequence.
# The trackers compensate it with task.association.cmc=boxes | truth (tracking_rl/tracking/cmc.py, docs/mot.md).
defaults: [/schema/scene/mot@_here_, _self_]   # scene.mot: tracking_rl/core/schema.py (MOTSceneParams, scene=table4's)
name: uav_mot
mot:
  burst:
    miss_rate: 0.1
  ego:
    translation_std: 2.0
    rotation_std: 0.001
    scale_std: 0.0005
