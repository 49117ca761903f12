seed: 1
device: cpu
threads: 1
resume: false
overwrite: false
progress: false
objective: mean_return
tuned: rl-zoo/dqn/MountainCar-v0
ablation: null
checkpoint: null
policy: null
env:
  num_envs: 1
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
  total_frames: 120000
  frames_per_batch: 16
  init_random_frames: 1008
  learning_starts: 1000
optim:
  batch_size: 128
  updates_per_batch: 8
  compile: false
eval:
  episodes: 100
  seed: 100000
  val_seed: 200000
  every_frames: 20000
  train_episodes: 16
  select: last
  converge_threshold: 0.05
  converge_hold_s: 1.0
  visible_threshold: 0.5
  video: 0
checkpointing:
  every_frames: 60000
log:
  every_batches: 64
report:
  dir: null
  group_by:
  - task.env_id
  - algo.name
  - tuned
  metrics: null
  reference:
    key: tuned
    title: RL Zoo (benchmark.md, one run)
    values:
      rl-zoo/dqn/CartPole-v1: 500.000 +- 0.000 at 50k
      rl-zoo/dqn/Acrobot-v1: -76.639 +- 11.752 at 100k
      rl-zoo/dqn/MountainCar-v0: -100.849 +- 9.925 at 120k
      rl-zoo/td3/Pendulum-v1: -151.855 +- 90.227 at 20k
      rl-zoo/ddpg/Pendulum-v1: -152.099 +- 94.282 at 20k
      rl-zoo/td3/MountainCarContinuous-v0: 93.483 +- 0.075 at 300k
      rl-zoo/ppo/CartPole-v1: 500.000 +- 0.000 at 100k
      rl-zoo/ppo/MountainCarContinuous-v0: 88.343 +- 2.572 at 20k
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
  name: gym
  _target_: tracking_rl.tasks.gym.GymTask
  env_id: MountainCar-v0
  max_episode_steps: 200
  action_levels: 5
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
  size: 10000
algo:
  name: dqn
  _target_: tracking_rl.agents.value.ValueAgent
  double: false
  dueling: false
  gamma: 0.98
  lr: 0.004
  hidden:
  - 256
  - 256
  loss_function: smooth_l1
  grad_clip: 10.0
  eps_init: 1.0
  eps_end: 0.07
  eps_anneal_frames: 24000
  n_step: 1
  target:
    kind: hard
    tau: 0.005
    interval: 300
  privileged_critic: false
  normalize_obs: false
logger:
  backend: csv
  project: tracking-rl
  video_every_frames: 0
data: null
