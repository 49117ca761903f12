backend: csv
project: tracking-rl
