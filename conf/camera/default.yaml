# @package env.camera
# 640x480 pinhole looking down (the IBVS seed normalises errors by 320 / 240).
width: 640
height: 480
hfov_deg: 90.0
fx: null        # null: from hfov_deg
fy: null
cx: null        # null: image centre
cy: null
roll_deg: 0.0   # mounting angles about the camera axes (thesis seed eq. 3.1)
pitch_deg: 0.0
yaw_deg: 0.0
