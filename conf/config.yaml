# tracking-rl: one training loop for every task and algorithm; every experiment is a config.
# python -m tracking_rl.train [group=option ...] [key=value ...]     (-m for sweeps)
defaults:
  - base_config       # the schema (tracking_rl/core/schema.py): every key, its type and default
  - _self_            # first: the groups and experiment/ files below override these values
  - scene: moving      # scene and algo before task: a task may pick its own (task=mot: scene=table4, algo=dddqn)
  - camera: default
  - perception: oracle
  - buffer: uniform
  - algo: td3
  - task: ibvs
  - preset: ideal       # the UAV's dynamics, camera mount, wind and sensing: ideal | realistic | hard (conf/preset/)
  - optional tuned: ${task}_${algo}_${buffer}_${preset}   # settings tuned for this task, algorithm, buffer and preset (conf/tuned/)
  - ablate: null        # ablate=wind | latency | ...: one disturbance of the preset switched off (conf/ablate/)
  - randomize: none     # randomize=realistic: training-time draws around the preset's values (conf/randomize/)
  - logger: csv
  - data: null          # task=mot: a data set on disk instead of the simulator (data=mot17|visdrone|uavdt data.root=PATH)
  - experiment: null

# The keys, their types and defaults: tracking_rl/core/schema.py (Config); a value set here or in a group option
# overrides the schema's. tracking_rl.experiment.validate.validate checks the ranges at start-up.

hydra:
  output_subdir: null         # the apps write .hydra/ themselves once they hold the run directory (tracking_rl/core/rundir.py)
  run:
    dir: outputs/${hydra:job.name}/${now:%Y-%m-%d_%H-%M-%S}_${task.name}_${runner:${policy},${algo.name}}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d_%H-%M-%S}
    # the job's overrides: <subdir>/.hydra/overrides.yaml; runner: policy=pid|ibvs|... when set, else algo.name
    subdir: ${hydra.job.num}_${task.name}_${runner:${policy},${algo.name}}_seed${seed}
