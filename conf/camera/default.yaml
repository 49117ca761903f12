# @package env.camera
# 640x480 pinhole looking down (the IBVS seed normalises errors by 320 / 240): the schema's defaults
# (tracking_rl/core/schema.py, CameraConfig).
