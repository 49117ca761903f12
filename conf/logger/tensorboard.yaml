backend: tensorboard
project: tracking-rl
