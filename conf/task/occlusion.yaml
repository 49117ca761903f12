# Occlusion-aware tracking (seed occlusion_avoidance_aerial_tracking_thesis): the IBVS task with occluder discs in
# the scene (scene=occluders), t_occ / time-to-exit / depth as state features and a penalty while the target is hidden.
defaults: [/schema/task/occlusion@_here_, _self_]  # the IBVS keys plus features, t_occ, Kalman filter: tracking_rl/core/schema.py (OcclusionTask)
name: occlusion
_target_: tracking_rl.tasks.occlusion.OcclusionTask
