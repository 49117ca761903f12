# @package _global_
# preset=ideal (the default): today's task as it always was. A point-mass UAV whose inner loop follows the
# velocity command at once, a gimbal-stabilised camera (level whatever the airframe does), still air, no latency,
# independent detector misses only (perception.miss_prob). Every key keeps the schema's default
# (tracking_rl/core/schema.py), so this file sets nothing; it exists so that sweeps can say preset=ideal,realistic.
preset: ideal
