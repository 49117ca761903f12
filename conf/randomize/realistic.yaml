# @package env.randomize
# randomize=realistic: per-episode draws (training env only) around preset=realistic's fixed values: the attitude
# lag 0.2 s, one frame of latency, a 1.8 m/s breeze with 0.7 m/s gusts. Evaluation keeps the preset's values.
attitude_tau: [0.1, 0.3]
latency: [0, 2]
wind_speed: [0.0, 3.0]
gust_std: [0.3, 1.0]
