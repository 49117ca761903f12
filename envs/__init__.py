"""The simulator: ``World`` (batched UAV, targets, occluders) and its TorchRL environment ``UAVTrackingEnv``.

The task built on it (perception, state, reward) is in ``tracking_rl.tasks``; its gymnasium view,
``TrackingRL/IBVS-v0``, is registered by importing ``tracking_rl.tasks``.
"""
