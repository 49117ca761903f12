# @package _global_
# ablate=body_camera: a gimbal-stabilised camera instead of the body-fixed one
ablation: body_camera
env:
  camera:
    mount: gimbal
