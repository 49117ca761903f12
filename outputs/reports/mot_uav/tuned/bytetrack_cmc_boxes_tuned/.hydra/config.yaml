seed: 0
device: cpu
threads: 1
resume: false
overwrite: false
progress: false
objective: HOTA
tuned: null
ablation: null
checkpoint: null
policy: null
env:
  num_envs: 8
  dt: 0.1
  max_steps: 150
  uav:
    v_max_xy: 3.0
    v_max_z: 1.5
    a_max_xy: 8.0
    a_max_z: 4.0
    tau: 0.0
    z_min: 3.0
    z_max: 30.0
    init_altitude:
    - 8.0
    - 12.0
    init_offset: 0.6
    model: point_mass
    action_latency: 0
    drag: 0.3
    vel_gain: 2.0
    attitude_tau: 0.1
    tilt_max_deg: 35.0
    thrust_max_g: 2.0
    yaw_rate_max: 1.0
  wind:
    mean:
    - 0.0
    - 0.0
    gust_std: 0.0
    gust_tau: 2.0
  camera:
    width: 640
    height: 480
    hfov_deg: 90.0
    fx: null
    fy: null
    cx: null
    cy: null
    roll_deg: 0.0
    pitch_deg: 0.0
    yaw_deg: 0.0
    mount: gimbal
  randomize:
    attitude_tau: null
    wind_speed: null
    gust_std: null
    latency: null
    dropout:
      p_enter: null
      p_exit: null
      miss_bad: null
video:
  codec: vp8
  fps: null
  inset: true
collector:
  total_frames: 40000
  frames_per_batch: 200
  init_random_frames: 2000
  learning_starts: 2000
optim:
  batch_size: 256
  updates_per_batch: 50
  compile: false
eval:
  episodes: 20
  seed: 100000
  val_seed: 200000
  every_frames: 10000
  train_episodes: 16
  select: best
  converge_threshold: 0.05
  converge_hold_s: 1.0
  visible_threshold: 0.5
  video: 0
checkpointing:
  every_frames: 10000
log:
  every_batches: 5
report:
  dir: null
  group_by:
  - task.name
  - algo.name
  - algo.gamma
  - buffer.kind
  metrics: null
  reference:
    key: null
    title: reported
    values: {}
sensing:
  latency: 0
  dropout:
    p_enter: 0.0
    p_exit: 0.5
    miss_bad: 1.0
  attitude_noise_deg: 0.0
  attitude_bias_deg: 0.0
preset: ideal
controller:
  pid:
    x:
      kp: 6.39
      ki: 1.97
      kd: 0.153
    'y':
      kp: 6.39
      ki: 1.97
      kd: 0.153
    z:
      kp: 0.974
      ki: 0.0
      kd: 0.0
    i_limit: 0.27
  ibvs:
    gain: 6.0
    derotate: false
  dodge_kf:
    gain: 1.0
    margin: 1.0
    lookahead: 1.0
    max_offset: 0.6
task:
  name: mot
  _target_: tracking_rl.tasks.mot.MOTTask
  detector:
    p_detect: 0.9
    min_visible: 0.3
    jitter: 0.05
    fp_rate: 1.0
    p_duplicate: 0.02
    clutter:
      count: 1
      rate: 0.3
  association:
    two_stage: true
    match_iou: 0.2
    high_score: 0.5
    low_score: 0.1
    second_match_iou: 0.5
    tentative_match_iou: 0.3
    fuse_score: true
    mask_weight: 0.0
    min_hits: 2
    report_lost: true
    cmc: boxes
  reward:
    correct: 1.0
    false_update: -1.0
    id_switch: -2.0
    missed_update: -1.0
    premature_termination: -1.0
    dead_coast: -0.5
    false_birth: -1.0
    missed_birth: -1.0
    horizon: 0
    iou_threshold: 0.5
    coast_iou: 0.5
  fusion:
    enabled: true
    alpha: 0.5
    threshold: 0.75
    kinds:
    - matched
    - unmatched_detection
  baseline:
    high_thresh: 0.4488710840246556
    low_thresh: 0.1
    match_iou: 0.21844160674993204
    second_match_iou: 0.5
    tentative_match_iou: 0.3
    new_track_thresh: 0.588300956283691
    max_time_lost: 59
    min_hits: 2
    fuse_score: true
    report_lost: false
  peers:
    sort: {}
    supervision: {}
    ocsort: {}
    botsort: {}
scene:
  name: uav_mot
  mot:
    width: 1280
    height: 720
    frames: 100
    num_targets: 10
    size_px:
    - 100.0
    - 100.0
    size_jitter: 0.0
    speed_px: 10.0
    turn_std_deg: 3.0
    entry_spread_deg: 60.0
    gt_min_visible: 0.1
    visibility_grid: 8
    occluders:
      count: 4
      size_px:
      - - 100.0
        - 200.0
      - - 100.0
        - 200.0
    burst:
      miss_rate: 0.1
      mean_length: 8.0
    ego:
      translation_std: 2.0
      rotation_std: 0.001
      scale_std: 0.0005
      correlation: 0.95
perception:
  backend: oracle
  max_det: 8
  miss_prob: 0.02
  min_visible: 0.3
  box_jitter: 0.01
  false_positives: 0.1
  fp_size:
  - 0.05
  - 0.2
  tp_score:
  - 0.8
  - 1.0
  fp_score:
  - 0.2
  - 0.6
  cls_score:
  - 0.9
  - 1.0
  fuse:
    mode: box
    weight: 0.5
    mask_threshold: 0.2
buffer:
  kind: uniform
  size: 200000
algo:
  name: dddqn
  _target_: tracking_rl.agents.value.ValueAgent
  double: true
  dueling: true
  gamma: 0.99
  lr: 0.0001
  hidden:
  - 128
  - 128
  loss_function: smooth_l1
  grad_clip: 10.0
  eps_init: 1.0
  eps_end: 0.05
  eps_anneal_frames: 20000
  n_step: 1
  target:
    kind: hard
    tau: 0.005
    interval: 500
  privileged_critic: false
  normalize_obs: false
logger:
  backend: csv
  project: tracking-rl
  video_every_frames: 0
data: null
tracker: bytetrack
motmetrics: true
