# @package _global_
# preset=realistic: what makes UAV visual servoing hard, at moderate strength.
# - a quadrotor (envs/dynamics.py): the velocity command goes to an autopilot that tilts the thrust, the attitude
#   answering with a 0.2 s lag (small multirotors: 0.1-0.3 s), at most 35 degrees of tilt;
# - a body-fixed camera: it turns with the airframe, so every acceleration moves the image (the under-actuated
#   IBVS problem: a controller must tell its own tilt from the target's motion);
# - a gusty breeze: 1.8 m/s mean (Beaufort 2) with Ornstein-Uhlenbeck gusts of 0.7 m/s std and 2 s correlation;
# - one frame (0.1 s) of perception latency: capture, inference and link at 10 Hz;
# - detection dropouts in bursts (a Gilbert-Elliott channel): 6% of frames lost, 3.3 frames a burst on average
#   (p_enter / (p_enter + p_exit) = 0.0625, 1 / p_exit);
# - an attitude estimate with 0.5 degrees of noise and a 1 degree bias per episode (a controller may de-rotate with it).
task:
  # the agents' observation holds the attitude estimate's roll and pitch: their counterpart of the ibvs law's
  # de-rotation (controller.ibvs.derotate below), the same information for both sides
  state_attitude: true
  # and the found flag and the altimeter: what both laws read besides the errors (their depth is the altitude)
  state_found: true
  state_altitude: true
env:
  uav:
    model: quadrotor
    attitude_tau: 0.2
    tilt_max_deg: 35.0
  camera:
    mount: body
  wind:
    mean: [1.5, 1.0]
    gust_std: 0.7
    gust_tau: 2.0
sensing:
  latency: 1
  dropout:
    p_enter: 0.02
    p_exit: 0.3
    miss_bad: 1.0
  attitude_noise_deg: 0.5
  attitude_bias_deg: 1.0
preset: realistic
controller:  # tuned on this preset's validation episodes (12 Optuna trials each, as on ideal)
  ibvs:
    derotate: true    # the body-fixed camera's features, re-projected into a level camera by the attitude estimate
    # python -m tracking_rl.evaluate -m experiment=tune_ibvs preset=realistic  -> validation mean_return 96.15
    gain: 0.329
  pid:
    # python -m tracking_rl.evaluate -m experiment=tune_pid preset=realistic  -> validation mean_return 85.64: the
    # lateral gain ends at the bottom of its range; any faster lateral loop tilts the body camera off the target
    x: {kp: 0.0115, ki: 0.0468, kd: 0.0104}
    'y': {kp: 0.0115, ki: 0.0468, kd: 0.0104}
    z: {kp: 0.969, ki: 0.0, kd: 0.0}
    i_limit: 0.971
