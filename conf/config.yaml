# tracking-rl: one training loop for every task and algorithm; every experiment is a config.
# python -m tracking_rl.train [group=option ...] [key=value ...]     (-m for sweeps)
defaults:
  - _self_            # first: the groups and experiment/ files below override these values
  - task: ibvs
  - scene: moving
  - camera: default
  - perception: oracle
  - buffer: uniform
  - algo: td3
  - logger: csv
  - data: null          # task=mot: a data set on disk instead of the simulator (data=mot17|visdrone|uavdt data.root=PATH)
  - experiment: null

seed: 0
device: cpu
threads: 1            # torch intra-op threads (same count -> same numbers; 1 is fastest for these small nets)
resume: false         # continue from <run dir>/checkpoints/last.pt (set hydra.run.dir to the killed run's dir)
progress: true        # tqdm bar
objective: mean_return  # the eval.json key a sweeper optimises
checkpoint: null      # tracking_rl.evaluate: the checkpoint to evaluate
policy: null          # tracking_rl.evaluate: or a scripted reference instead, follow | dodge (ground truth, continuous algo)

env:                  # the simulator (envs/); env.targets comes from scene=, env.camera from camera=
  num_envs: 8
  dt: 0.1
  max_steps: 150      # 15 s episodes
  uav:
    v_max_xy: 3.0
    v_max_z: 1.5
    a_max_xy: 8.0
    a_max_z: 4.0
    tau: 0.0          # first-order lag of the inner-loop controller (s); 0 = follows the command
    z_min: 3.0
    z_max: 30.0
    init_altitude: [8.0, 12.0]
    init_offset: 0.6  # initial target position: up to this fraction of the half-image from the centre

collector:
  total_frames: 40_000
  frames_per_batch: 200       # env.num_envs x steps per batch
  init_random_frames: 2_000   # uniform random actions first
  learning_starts: 2_000

optim:
  batch_size: 256
  updates_per_batch: 50       # gradient steps per collected batch

eval:
  episodes: 20
  seed: 100_000               # held-out test episodes: training envs use `seed`
  val_seed: 200_000           # validation episodes of the periodic evaluation
  every_frames: 10_000        # periodic validation during training
  train_episodes: 16          # episodes per validation
  select: best                # final policy: best on validation (objective) | last
  converge_threshold: 0.05
  converge_hold_s: 1.0
  visible_threshold: 0.5     # visible_fraction: frames where at least this fraction of the target is in view and unoccluded

checkpointing:
  every_frames: 10_000        # also resets the collector, so a resumed run matches an uninterrupted one

log:
  every_batches: 5

report:                       # tracking_rl.report: tabulate a sweep
  dir: null
  group_by: [task.name, algo.name, algo.gamma, buffer.kind]
  metrics: [mean_return, lost_rate, convergence_time_median_s, final_error_median]

hydra:
  run:
    dir: outputs/${hydra:job.name}/${now:%Y-%m-%d_%H-%M-%S}_${task.name}_${algo.name}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${task.name}_${algo.name}_seed${seed}   # the job's overrides: <subdir>/.hydra/overrides.yaml
