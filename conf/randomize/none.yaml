# @package env.randomize
# randomize=none (the default): no training-time randomisation; every env runs the preset's fixed values
