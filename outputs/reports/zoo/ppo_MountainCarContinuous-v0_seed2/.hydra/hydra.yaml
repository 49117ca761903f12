hydra:
  run:
    dir: /work/runs/zoo_e/5_ppo_MountainCarContinuous-v0_seed2
  sweep:
    dir: outputs/sweeps/zoo/agents_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${algo.name}_${task.env_id}_seed${seed}
  launcher:
    _target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
    n_jobs: 2
    backend: null
    prefer: processes
    require: null
    verbose: 0
    timeout: null
    pre_dispatch: 2*n_jobs
    batch_size: auto
    temp_folder: null
    max_nbytes: null
    mmap_mode: r
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params:
      zoo: dqn_cartpole,dqn_acrobot,dqn_mountaincar,td3_pendulum,ddpg_pendulum,td3_mountaincarcontinuous,ppo_cartpole,ppo_mountaincarcontinuous
      seed: 0,1,2
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: RUN
  searchpath: []
  callbacks:
    report:
      _target_: tracking_rl.experiment.report.ReportCallback
  output_subdir: null
  overrides:
    hydra:
    - hydra.run.dir=/work/runs/zoo_e/5_ppo_MountainCarContinuous-v0_seed2
    - hydra.mode=RUN
    task:
    - experiment=zoo
    - zoo=ppo_mountaincarcontinuous
    - seed=2
    - progress=False
  job:
    name: train
    chdir: null
    override_dirname: experiment=zoo,progress=False,seed=2,zoo=ppo_mountaincarcontinuous
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/wt-zoo
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/wt-zoo/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/runs/zoo_e/5_ppo_MountainCarContinuous-v0_seed2
    choices:
      experiment: zoo
      zoo: ppo_mountaincarcontinuous
      data: null
      logger: csv
      randomize: none
      ablate: null
      tuned: null
      preset: ideal
      task: gym
      algo: ppo
      buffer: uniform
      perception: oracle
      camera: default
      scene: moving
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: parallel
      hydra/output: default
  verbose: false
