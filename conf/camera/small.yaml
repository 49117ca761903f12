# @package env.camera
# Small images for fast pixel-based training (the other keys: tracking_rl/core/schema.py, CameraConfig).
width: 128
height: 96
