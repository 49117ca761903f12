# @package env.camera
# Small images for fast pixel-based training (the other keys: tracking_rl/schema.py, CameraConfig).
width: 128
height: 96
