hydra:
  run:
    dir: /work/runs/mot_uav_eval/coast_cmc_none_tuned
  sweep:
    dir: outputs/mot_evaluate_sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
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
  callbacks: {}
  output_subdir: null
  overrides:
    hydra:
    - hydra.run.dir=/work/runs/mot_uav_eval/coast_cmc_none_tuned
    - hydra.mode=RUN
    task:
    - tracker=bytetrack
    - scene=uav_mot
    - task.association.cmc=none
    - task.baseline.report_lost=true
    - task.baseline.high_thresh=0.6908278353185456
    - task.baseline.match_iou=0.1713415795989871
    - task.baseline.max_time_lost=5
    - task.baseline.new_track_thresh=0.40927359844345346
    - tuned=tune_mot_coast_uav_mot_cmc_none
    - progress=false
  job:
    name: mot_evaluate
    chdir: null
    override_dirname: progress=false,scene=uav_mot,task.association.cmc=none,task.baseline.high_thresh=0.6908278353185456,task.baseline.match_iou=0.1713415795989871,task.baseline.max_time_lost=5,task.baseline.new_track_thresh=0.40927359844345346,task.baseline.report_lost=true,tracker=bytetrack,tuned=tune_mot_coast_uav_mot_cmc_none
    id: ???
    num: ???
    config_name: mot_evaluate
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
    cwd: /work/wt-tune
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/wt-tune/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/runs/mot_uav_eval/coast_cmc_none_tuned
    choices:
      experiment: null
      data: null
      logger: csv
      randomize: none
      ablate: null
      tuned: tune_mot_coast_uav_mot_cmc_none
      preset: ideal
      task: mot
      algo: dddqn
      buffer: uniform
      perception: oracle
      camera: default
      scene: uav_mot
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
