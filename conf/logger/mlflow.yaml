backend: mlflow
project: tracking-rl
