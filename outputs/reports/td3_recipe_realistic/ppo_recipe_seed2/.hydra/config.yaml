seed: 2
device: cpu
threads: 1
resume: false
overwrite: false
progress: false
objective: mean_return
tuned: null
ablation: null
checkpoint: null
policy: null
env:
  num_envs: 1024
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
    model: quadrotor
    action_latency: 0
    drag: 0.3
    vel_gain: 2.0
    attitude_tau: 0.2
    tilt_max_deg: 35.0
    thrust_max_g: 2.0
    yaw_rate_max: 1.0
  wind:
    mean:
    - 1.5
    - 1.0
    gust_std: 0.7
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
    mount: body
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
  total_frames: 13107200
  frames_per_batch: 32768
  init_random_frames: 2000
  learning_starts: 2000
optim:
  batch_size: 256
  updates_per_batch: 50
  compile: false
eval:
  episodes: 50
  seed: 100000
  val_seed: 200000
  every_frames: 655360
  train_episodes: 64
  select: best
  converge_threshold: 0.05
  converge_hold_s: 1.0
  visible_threshold: 0.5
  video: 0
checkpointing:
  every_frames: 655360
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
  latency: 1
  dropout:
    p_enter: 0.02
    p_exit: 0.3
    miss_bad: 1.0
  attitude_noise_deg: 0.5
  attitude_bias_deg: 1.0
preset: realistic
controller:
  pid:
    x:
      kp: 0.0115
      ki: 0.0468
      kd: 0.0104
    'y':
      kp: 0.0115
      ki: 0.0468
      kd: 0.0104
    z:
      kp: 0.969
      ki: 0.0
      kd: 0.0
    i_limit: 0.971
  ibvs:
    gain: 0.329
    derotate: true
  dodge_kf:
    gain: 1.0
    margin: 1.0
    lookahead: 1.0
    max_offset: 0.6
task:
  name: ibvs
  _target_: tracking_rl.tasks.ibvs.IBVSTask
  desired_area_frac: 0.02
  action_levels:
  - 5
  - 5
  - 3
  lost_reward: -100.0
  state_attitude: true
  state_command: false
  state_found: true
  state_altitude: true
  history: 4
  residual: null
  residual_scale: 0.5
  reward:
    w1: 1.0
    w2: 0.1
    w3: 0.5
    w4: 0.05
    w5: 0.05
scene:
  targets:
    num: 1
    motion: constant_velocity
    speed:
    - 0.0
    - 1.0
    speed_max: 3.0
    acc_max: 0.3
    turn_rate_max: 0.5
    turn_prob: 0.05
    stop_prob: 0.0
    stop_mean_s: 2.0
    length:
    - 3.5
    - 4.5
    width:
    - 1.6
    - 2.0
    num_classes: 1
    arena_half: 200.0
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
  name: ppo
  _target_: tracking_rl.agents.ppo.PPOAgent
  gamma: 0.99
  gae_lambda: 0.95
  lr: 0.001
  lr_anneal: true
  hidden:
  - 64
  - 64
  loss_function: smooth_l1
  grad_clip: 0.5
  clip_epsilon: 0.2
  epochs: 10
  minibatches: 8
  entropy_coef: 0.0
  critic_coef: 0.5
  normalize_advantage: true
  normalize_obs: true
  target_kl: null
  init_log_std: -1.5
  privileged_critic: true
logger:
  backend: csv
  project: tracking-rl
  video_every_frames: 0
data: null
