# @package _global_
# ablate=attitude_noise: an exact attitude estimate (no noise, no bias)
ablation: attitude_noise
sensing:
  attitude_noise_deg: 0.0
  attitude_bias_deg: 0.0
