# @package env.camera
# Small images for fast pixel-based training.
width: 128
height: 96
hfov_deg: 90.0
fx: null        # null: from hfov_deg
fy: null
cx: null        # null: image centre
cy: null
roll_deg: 0.0   # mounting angles about the camera axes (thesis seed eq. 3.1)
pitch_deg: 0.0
yaw_deg: 0.0
