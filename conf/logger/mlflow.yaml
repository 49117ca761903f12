defaults: [/schema/logger/logger@_here_, _self_]   # keys and defaults: tracking_rl/core/schema.py (LoggerConfig)
backend: mlflow
