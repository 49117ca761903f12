backend: none
project: tracking-rl
