backend: wandb
project: tracking-rl
