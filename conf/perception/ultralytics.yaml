# Rendered pixels -> your own ultralytics YOLOv8 detect / segment weights (optional extra: pip install
# 'tracking-rl[ultralytics]') -> fusion. Nothing is downloaded: perception.weights must name your .pt file.
defaults: [/schema/perception/ultralytics@_here_, _self_]   # keys and defaults: tracking_rl/core/schema.py (UltralyticsPerception)
backend: ultralytics
