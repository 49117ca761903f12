"""The config schema: dataclasses registered in Hydra's ConfigStore, the single source of the defaults.

``conf/config.yaml`` starts its defaults list with ``base_config`` (:class:`Config`); each option of a group
starts its own defaults list with the schema of its family (``schema/<group>/<name>`` in the ConfigStore, one
dataclass per option or family, so that each rejects the keys of the others), e.g. ``conf/algo/td3.yaml``::

    defaults: [/schema/algo/ddpg@_here_, _self_]
    name: td3
    td3: true

so a YAML file holds only what the option changes. Hydra then rejects at composition a key that is not in the
schema (``algo.nosuch=1``) and a value of the wrong type (``algo.gamma=abc``), naming the full key;
``tracking_rl.experiment.validate.validate`` rejects keys added with ``+`` (``+algo.nosuch=1``), which Hydra lets through, and the
value ranges a type cannot express. Import this module before Hydra composes (the apps and
``tracking_rl.tasks.gymnasium.compose_config`` do): importing it registers the schema.

The value sets below (``BUFFER_KINDS`` ...) are what ``validate`` checks string-valued choices against.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

LOSS_FUNCTIONS = ("l1", "l2", "smooth_l1")
TARGET_KINDS = ("soft", "hard")
NOISE_KINDS = ("gaussian", "ou")
BUFFER_KINDS = ("uniform", "prioritized")
LOGGER_BACKENDS = ("csv", "none", "tensorboard", "wandb", "mlflow")
PERCEPTION_BACKENDS = ("oracle", "classical", "nano", "ultralytics")
FUSE_MODES = ("box", "weighted", "product")
SELECT = ("best", "last")
OCCLUSION_FEATURES = ("estimate", "t_occ", "t_exit", "depth")
T_OCC_FORMULAS = ("exact", "thesis")
KALMAN_MODELS = ("cv", "ca")
DATA_FORMATS = ("mot", "visdrone", "uavdt")
CMC_MODES = ("none", "boxes", "truth")    # task.association.cmc (tracking_rl.tracking.cmc)
SCRIPTED_POLICIES = ("follow", "dodge")     # privileged references (tracking_rl.agents.scripted)
CLASSICAL_POLICIES = ("pid", "ibvs", "dodge_kf")  # onboard classical controllers (tracking_rl.agents.classical;
#                                                    dodge_kf: tracking_rl.agents.dodge_kf, task=occlusion only)


def _list(*values):
    return field(default_factory=lambda: list(values))


# ---------------------------------------------------------------------------------------------------- env, camera
@dataclass
class UAVConfig:
    v_max_xy: float = 3.0
    v_max_z: float = 1.5
    a_max_xy: float = 8.0
    a_max_z: float = 4.0
    tau: float = 0.0            # first-order lag of the inner-loop controller (s); 0 = follows the command
    z_min: float = 3.0
    z_max: float = 30.0
    init_altitude: List[float] = _list(8.0, 12.0)
    init_offset: float = 0.6    # initial target position: up to this fraction of the half-image from the centre
    # the vehicle (envs/dynamics.py's docstring has the equations): point_mass (the lag above) | quadrotor
    model: str = "point_mass"
    action_latency: int = 0     # steps between issuing a velocity command and applying it (both models)
    drag: float = 0.3           # linear drag against the air-relative velocity (1/s); how the wind acts
    # quadrotor only
    vel_gain: float = 2.0       # inner velocity loop: desired acceleration = vel_gain (v_cmd - v) + drag v_cmd (1/s)
    attitude_tau: float = 0.1   # first-order attitude response (s); 0 = at once
    tilt_max_deg: float = 35.0  # total tilt (and so roll and pitch) limit, in (0, 90) degrees
    thrust_max_g: float = 2.0   # maximum thrust-to-weight ratio, >= 1
    yaw_rate_max: float = 1.0   # rad/s; the yaw is held at its reset value (the action has no yaw channel)


@dataclass
class WindConfig:
    """env.wind: a mean wind plus an Ornstein-Uhlenbeck gust per environment and axis, acting through env.uav.drag."""

    mean: List[float] = _list(0.0, 0.0)   # m/s (east, north)
    gust_std: float = 0.0                 # m/s, stationary standard deviation per axis; 0 = no gusts (no draws)
    gust_tau: float = 2.0                 # s, correlation time


@dataclass
class DropoutRanges:
    """env.randomize.dropout: per-episode ranges of sensing.dropout's rates (each null: the preset's value)."""

    p_enter: Optional[List[float]] = None   # [low, high] in [0, 1]
    p_exit: Optional[List[float]] = None    # [low, high] in (0, 1]
    miss_bad: Optional[List[float]] = None  # [low, high] in [0, 1]


@dataclass
class RandomizeConfig:
    """env.randomize: training-time domain randomisation, drawn per environment at each of its resets.

    Each key is a ``[low, high]`` range drawn uniformly (integers for ``latency``), or null: that parameter keeps the
    preset's fixed value. All null (the default) is off: no extra random draws, the outputs of a config without
    randomisation. Only the training env draws; every evaluation (held-out, validation, tracking_rl.evaluate)
    runs the preset's fixed values. A range replaces the value it randomises (named below).
    """

    attitude_tau: Optional[List[float]] = None  # s, >= 0: env.uav.attitude_tau (env.uav.model=quadrotor)
    # m/s, >= 0: the mean wind's speed, blowing towards a heading drawn uniformly in [0, 2 pi): env.wind.mean
    wind_speed: Optional[List[float]] = None
    gust_std: Optional[List[float]] = None      # m/s, >= 0: env.wind.gust_std
    # frames, integers >= 0: sensing.latency (a List[Any]: a non-integer reaches validate's one-line error)
    latency: Optional[List[Any]] = None
    dropout: DropoutRanges = field(default_factory=DropoutRanges)  # sensing.dropout.*


@dataclass
class CameraConfig:
    """camera=default: a 640x480 pinhole looking down (the IBVS seed normalises errors by 320 / 240)."""

    width: int = 640
    height: int = 480
    hfov_deg: float = 90.0
    fx: Optional[float] = None  # null: from hfov_deg
    fy: Optional[float] = None
    cx: Optional[float] = None  # null: image centre
    cy: Optional[float] = None
    roll_deg: float = 0.0       # mounting angles about the camera axes (thesis seed eq. 3.1)
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    mount: str = "gimbal"       # gimbal: stabilised, the attitude does not turn it | body: fixed to the airframe


@dataclass
class EnvConfig:
    """The simulator (envs/); the targets and occluders come from scene=, env.camera from camera=."""

    num_envs: int = 8
    dt: float = 0.1
    max_steps: int = 150        # 15 s episodes
    uav: UAVConfig = field(default_factory=UAVConfig)
    wind: WindConfig = field(default_factory=WindConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    randomize: RandomizeConfig = field(default_factory=RandomizeConfig)


# ---------------------------------------------------------------------------------------------------- loop sections
@dataclass
class CollectorConfig:
    total_frames: int = 40_000          # a multiple of frames_per_batch (checked)
    frames_per_batch: int = 200         # env.num_envs x steps per batch (a multiple of env.num_envs, checked)
    init_random_frames: int = 2_000     # uniform random actions first
    learning_starts: int = 2_000


@dataclass
class OptimConfig:
    batch_size: int = 256
    updates_per_batch: int = 50         # gradient steps per collected batch
    compile: bool = False               # torch.compile the gradient steps (needs a C++ compiler; the first steps
    #                                     compile, tens of seconds on a small CPU: worth it for long runs)


@dataclass
class EvalConfig:
    episodes: int = 20
    seed: int = 100_000                 # held-out test episodes: training envs use `seed`
    val_seed: int = 200_000             # validation episodes of the periodic evaluation
    every_frames: int = 10_000          # periodic validation during training
    train_episodes: int = 16            # episodes per validation
    select: str = "best"                # final policy: best on validation (objective) | last
    converge_threshold: float = 0.05
    converge_hold_s: float = 1.0
    visible_threshold: float = 0.5      # visible_fraction: frames where at least this fraction of the target is in
    #                                     view and unoccluded
    video: int = 0                      # the first N held-out episodes as annotated videos, <run>/videos/ (0: none)


@dataclass
class VideoConfig:
    """video: how episode videos are written (eval.video, logger.video_every_frames; tracking_rl/viz)."""

    codec: str = "vp8"                  # vp8 (WebM, plays in every browser) | vp9 (WebM) | h264 (MP4, needs libx264)
    fps: Optional[float] = None         # null: real time (1 / env.dt)
    inset: bool = True                  # the top-down world inset (UAV tasks)


@dataclass
class CheckpointingConfig:
    every_frames: int = 10_000          # also resets the collector, so a resumed run matches an uninterrupted one


@dataclass
class LogConfig:
    every_batches: int = 5


@dataclass
class ReferenceConfig:
    """report.reference: a column of what a source reports, by a group key's label (text, never computed with)."""

    key: Optional[str] = None            # the report.group_by key whose labels the values are keyed by; null: no column
    title: str = "reported"              # the column's heading
    values: Dict[str, str] = field(default_factory=dict)   # label -> text; a label not listed shows "-"


@dataclass
class ReportConfig:
    """tracking_rl.report: tabulate a sweep."""

    dir: Optional[str] = None
    # config keys (dotted); "a|b": the first of a, b that is set (policy|algo.name: a classical law, else the algorithm)
    group_by: List[str] = _list("task.name", "algo.name", "algo.gamma", "buffer.kind")
    # the eval.json keys to tabulate; null: the runs' tasks' defaults (Task.report_metrics)
    metrics: Optional[List[str]] = None
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)


# ---------------------------------------------------------------------------------------------------- task=
@dataclass
class IBVSReward:
    """Seed eq. (9) weights."""

    w1: float = 1.0
    w2: float = 0.1
    w3: float = 0.5
    w4: float = 0.05
    w5: float = 0.05


@dataclass
class IBVSTask:
    """task=ibvs: image-based visual servoing (seed drl_ibvs_uav_ddpg_td3_per), keep one ground target centred."""

    name: str = MISSING
    _target_: str = MISSING            # the Task class, set by conf/task/<name>.yaml
    desired_area_frac: float = 0.02     # desired box area A_d as a fraction of the image (e_a = sqrt(A / A_d) - 1)
    action_levels: List[int] = _list(5, 5, 3)  # DQN family: velocity grid per axis (vx, vy, vz) -> 75 actions
    lost_reward: float = -100.0         # and the episode ends when the target's centre leaves the image
    # the observation also holds the attitude estimate's roll and pitch ([8] instead of eq. 8's [6]): on a body
    # camera the agent's counterpart of the ibvs law's de-rotation (on in preset=realistic|hard)
    state_attitude: bool = False
    # and then the velocity command the last step applied, over the action bounds (3 more entries): what the
    # autopilot is still executing under an attitude lag and latency, which the errors alone do not say
    state_command: bool = False
    # and then the found flag (1.0 / 0.0, ("ibvs", "found")), then the altitude over ALTITUDE_SCALE_M = 10 m
    # (tracking_rl.transforms.ibvs_state): what the classical laws read besides the errors (on in preset=realistic|hard)
    state_found: bool = False
    state_altitude: bool = False
    # the last K steps, oldest first, after everything else: each its applied command over the action bounds and the
    # error and found flag it started from (tracking_rl.transforms.history); 0: none. An integer >= 0: the float in
    # the type lets `task.history=1.5` reach validate's one-line error
    history: Union[int, float] = 0
    # residual RL: the agent's action (after its adapter, in m/s) times residual_scale is added to this classical
    # law's command (controller.*), the sum saturated at the action bounds; null: the agent alone
    residual: Optional[str] = None      # null | ibvs
    residual_scale: float = 0.5         # in (0, 1]
    reward: IBVSReward = field(default_factory=IBVSReward)


@dataclass
class KalmanConfig:
    """Over the back-projected detections (tracking_rl.estimation.kalman)."""

    model: str = "cv"                   # cv | ca
    accel_std: float = 0.5              # process noise: white acceleration (cv, m/s^2) or jerk (ca, m/s^3)
    meas_std_px: float = 1.5            # detection centre noise in pixels, scaled by depth / focal
    init_vel_std: float = 2.0
    init_acc_std: float = 1.0


@dataclass
class OcclusionTask(IBVSTask):
    """task=occlusion: the IBVS task (its keys too) with occluder discs in the scene (scene=occluders), t_occ /
    time-to-exit / depth state features and a penalty while the target is hidden."""

    features: List[str] = _list(*OCCLUSION_FEATURES)  # any subset: the ablation switches t_occ off
    t_occ_formula: str = "exact"        # exact (first entry into the disc's shadow) | thesis (eq. 3.5 / 3.10, fixed)
    horizon_s: float = 5.0              # t_occ and t_exit urgency horizon: 1 - min(t, H) / H
    target_extent_m: float = 2.8        # assumed target size for the depth D = H F / P (known-size assumption)
    depth_ref: float = 10.0             # depth feature log(D / depth_ref)
    hidden_penalty: float = 2.0         # subtracted from the IBVS reward on every step the target is hidden
    visible_threshold: float = 0.5      # hidden: less than this fraction of the target in view and unoccluded
    kalman: KalmanConfig = field(default_factory=KalmanConfig)


@dataclass
class GymTask:
    """task=gym: any gymnasium task through TorchRL's GymEnv (task=gym task.env_id=CartPole-v1)."""

    name: str = MISSING
    _target_: str = MISSING            # the Task class, set by conf/task/<name>.yaml
    env_id: str = "CartPole-v1"
    max_episode_steps: int = 500        # evaluation horizon
    action_levels: int = 5              # DQN family on a continuous task: levels per action axis


@dataclass
class MOTClutter:
    count: int = 1
    rate: float = 0.3


@dataclass
class MOTDetector:
    """Noisy oracle over the simulator's ground truth (tracking_rl/mot/detections.py)."""

    p_detect: float = 0.9               # detection probability of a fully visible target
    min_visible: float = 0.3            # no detection below this visible fraction
    jitter: float = 0.05                # box-coordinate noise std, fraction of the box size
    fp_rate: float = 1.0                # false positives per frame (Poisson)
    p_duplicate: float = 0.02           # a second, shifted box on a target
    clutter: MOTClutter = field(default_factory=MOTClutter)  # persistent false alarms at fixed spots


@dataclass
class MOTAssociation:
    """Candidate pairs (tracking_rl.tracking.TrackerConfig): ByteTrack's own, so the agent and the rule-based
    baseline decide over the same pairs."""

    two_stage: bool = True
    match_iou: float = 0.2
    high_score: float = 0.5
    low_score: float = 0.1
    second_match_iou: float = 0.5
    tentative_match_iou: float = 0.3
    fuse_score: bool = True
    mask_weight: float = 0.0            # > 0: mix mask IoU into the similarity where masks exist
    min_hits: int = 2
    report_lost: bool = True            # the agent's COAST reports the track at its predicted box
    cmc: str = "none"                   # camera-motion compensation of the Kalman predictions (every tracker=
    #                                     rl | bytetrack): none | boxes (estimated from the matched boxes) | truth
    #                                     (the simulator's stored camera: an oracle); tracking_rl/tracking/cmc.py


@dataclass
class MOTReward:
    """tracking_rl/mot/rewards.py: +correct for a right decision, else the named penalty."""

    correct: float = 1.0
    false_update: float = -1.0
    id_switch: float = -2.0
    missed_update: float = -1.0
    premature_termination: float = -1.0
    dead_coast: float = -0.5
    false_birth: float = -1.0
    missed_birth: float = -1.0
    horizon: int = 0                    # COAST is right while the track's target is in view (ground-truth row,
    #                                     hidden or not) on this frame or one of the next `horizon` frames
    iou_threshold: float = 0.5          # detection-to-target matching
    coast_iou: float = 0.5              # ... and, while the target is on the frame, the prediction overlaps it
    #                                     this much


@dataclass
class MOTFusion:
    """Seed eq. (10)-(11), Algorithm 2: accept iff alpha C + (1 - alpha) Q/max Q > threshold (tracking only:
    training explores epsilon-greedily on Q)."""

    enabled: bool = True
    alpha: float = 0.5                  # chosen on the validation sequences (eval.val_seed on) with a DDDQN over
    threshold: float = 0.75             # alpha 0-0.75 x threshold 0.5-0.9; enabled=false: the greedy arg-max
    kinds: List[str] = _list("matched", "unmatched_detection")


@dataclass
class MOTBaseline:
    """tracker=bytetrack (tracking_rl.tracking.ByteTrackPolicy thresholds)."""

    high_thresh: float = 0.5
    low_thresh: float = 0.1
    match_iou: float = 0.2
    second_match_iou: float = 0.5
    tentative_match_iou: float = 0.3
    new_track_thresh: float = 0.6
    max_time_lost: int = 30
    min_hits: int = 2
    fuse_score: bool = True
    report_lost: bool = False           # true: also report lost tracks at their predictions while they coast


@dataclass
class MOTPeers:
    """tracker=sort | supervision | ocsort | botsort: the keyword arguments of Roboflow ``trackers``' SORTTracker,
    ByteTrackTracker, OCSORTTracker and BoTSORTTracker (tracking_rl.mot.reference); empty: the library's defaults."""

    sort: Dict[str, Any] = field(default_factory=dict)
    supervision: Dict[str, Any] = field(default_factory=dict)
    ocsort: Dict[str, Any] = field(default_factory=dict)
    botsort: Dict[str, Any] = field(default_factory=dict)


@dataclass
class MOTTask:
    """task=mot: a DQN-family agent makes the track life-cycle decisions ByteTrack hard-codes."""

    name: str = MISSING
    _target_: str = MISSING            # the Task class, set by conf/task/<name>.yaml
    detector: MOTDetector = field(default_factory=MOTDetector)
    association: MOTAssociation = field(default_factory=MOTAssociation)
    reward: MOTReward = field(default_factory=MOTReward)
    fusion: MOTFusion = field(default_factory=MOTFusion)
    baseline: MOTBaseline = field(default_factory=MOTBaseline)
    peers: MOTPeers = field(default_factory=MOTPeers)


# ---------------------------------------------------------------------------------------------------- scene=
@dataclass
class TargetsConfig:
    """scene.targets (envs.config.TargetConfig): the defaults are scene=moving's, one target at constant velocity."""

    num: int = 1
    motion: str = "constant_velocity"
    speed: List[float] = _list(0.0, 1.0)
    speed_max: float = 3.0
    acc_max: float = 0.3
    turn_rate_max: float = 0.5
    turn_prob: float = 0.05
    stop_prob: float = 0.0              # random_turns: per step, the probability that a moving target stops (0: never)
    stop_mean_s: float = 2.0            # mean stop duration (s): a stopped target starts again w.p. dt / stop_mean_s
    length: List[float] = _list(3.5, 4.5)
    width: List[float] = _list(1.6, 2.0)
    num_classes: int = 1
    arena_half: float = 200.0


@dataclass
class OccludersConfig:
    """scene.occluders (envs.config.OccluderConfig): horizontal table-top discs."""

    num: int = 3
    radius: List[float] = _list(0.8, 1.4)   # m
    height: List[float] = _list(2.0, 2.8)   # m, below uav.z_min = 3 (checked): tall enough that an offset view can
    #                                         see past them
    placement: str = "path"             # on the target's initial motion, t in path_time seconds ahead | uniform
    path_time: List[float] = _list(2.0, 13.0)
    lateral: float = 0.5                # sideways offset, in radii
    spread: float = 10.0                # placement=uniform: half-size of the square around the target (m)
    clear_at_reset: bool = True         # no disc hides the target at reset


@dataclass
class TargetsScene:
    """scene=moving | static | random_turns | crowd: ground targets, no occluders."""

    targets: TargetsConfig = field(default_factory=TargetsConfig)


@dataclass
class OccludersScene:
    """scene=occluders: ground targets and table-top discs."""

    targets: TargetsConfig = field(default_factory=TargetsConfig)
    occluders: OccludersConfig = field(default_factory=OccludersConfig)


@dataclass
class MOTOccluders:
    """scene.mot.occluders (envs.mot_scene.MOTOccluderConfig): static axis-aligned rectangles, ``count`` per
    sequence, width in ``size_px[0]``, height in ``size_px[1]`` (pixels)."""

    count: int = 4
    # [[w_lo, w_hi], [h_lo, h_hi]]: a List[Any] (OmegaConf's nested float lists refuse integers; the ranges are
    # MOTSceneConfig.validate's)
    size_px: List[Any] = field(default_factory=lambda: [[100.0, 200.0], [100.0, 200.0]])


@dataclass
class MOTBurst:
    """scene.mot.burst (tracking_rl.mot.detections.BurstConfig, which checks the ranges): the noisy oracle's
    per-target miss bursts, a two-state Gilbert-Elliott chain over each target's frames (bad: missed); off by
    default. A scene key rather than ``task.detector``'s: the scene options compose before the task's schema, which
    would reset a ``task.detector`` value set by a scene (docs/mot.md)."""

    miss_rate: float = 0.0              # stationary share of a target's frames in the bad state, in [0, 1); 0: off
    mean_length: float = 8.0            # mean bad run (frames), >= 1: about 0.3 s of 25-30 fps UAV video


@dataclass
class MOTEgo:
    """scene.mot.ego (envs.mot_scene.MOTSceneConfig checks the ranges): the camera's ego-motion, a smooth random
    similarity transform of the whole image per frame (envs/mot_scene.py, ``SceneBatch.camera``); off by default
    (every std 0: a static camera, the scene drawn exactly as without this key). Each of the 4 camera velocities
    (image drift x, y; roll rate; log-scale rate) is a stationary AR(1) process with lag-1 autocorrelation
    ``correlation`` and the std below; the pose is their running sum from the identity at frame 1."""

    translation_std: float = 0.0        # image drift per axis (pixels/frame), stationary std; >= 0
    rotation_std: float = 0.0           # roll about the image centre (radians/frame), stationary std; >= 0
    scale_std: float = 0.0              # d log(scale) per frame (1/frame; altitude change, scale = Z_1 / Z_t); >= 0
    correlation: float = 0.95           # lag-1 autocorrelation of each velocity, in [0, 1): time constant
    #                                     -1 / ln(correlation) frames (0.95: about 20 frames, 0.7 s at 30 fps)


@dataclass
class MOTSceneParams:
    """scene.mot (envs.mot_scene.MOTSceneConfig, which checks the ranges): the image-plane MOT scene; the defaults
    are scene=table4's, the seed's Table 4 (10 objects of 100 x 100 px at 10 px/frame, 100 frames)."""

    width: int = 1280                   # the image (pixels)
    height: int = 720
    frames: int = 100                   # per sequence
    num_targets: int = 10               # in view on every frame (a target that leaves is replaced at the border)
    size_px: List[float] = _list(100.0, 100.0)  # [w, h] of a box
    size_jitter: float = 0.0            # each box side times 1 + size_jitter * U(-1, 1)
    speed_px: float = 10.0              # pixels per frame along the heading (>= 0; 0: parked targets)
    turn_std_deg: float = 3.0           # heading random walk, std per frame
    entry_spread_deg: float = 60.0      # an entering target heads inwards within this of the border's normal
    gt_min_visible: float = 0.1         # ground-truth rows less visible than this score 0 (not evaluated)
    visibility_grid: int = 8            # sample points per box side of the visible fraction
    occluders: MOTOccluders = field(default_factory=MOTOccluders)
    burst: MOTBurst = field(default_factory=MOTBurst)  # the detector's miss bursts in this scene (off)
    ego: MOTEgo = field(default_factory=MOTEgo)  # the camera's ego-motion (off)


@dataclass
class MOTScene:
    """scene=table4 | mot_crowd | uav_mot: an image-plane scene (envs/mot_scene.py) for task=mot."""

    name: str = MISSING
    mot: MOTSceneParams = field(default_factory=MOTSceneParams)


# ---------------------------------------------------------------------------------------------------- perception=
@dataclass
class FuseConfig:
    mode: str = "box"                   # box | weighted | product (tracking_rl/transforms/fuse.py)
    weight: float = 0.5
    mask_threshold: float = 0.2


@dataclass
class RenderConfig:
    background: str = "texture"
    brightness_jitter: float = 0.2
    noise_std: float = 4.0
    target_texture: bool = True


@dataclass
class OraclePerception:
    """perception=oracle: detections from the projected ground truth, with a detector's failure modes."""

    backend: str = MISSING
    max_det: int = 8
    miss_prob: float = 0.02
    min_visible: float = 0.3            # a target less in view than this is never detected
    box_jitter: float = 0.01            # std of each box coordinate, as a fraction of the box side
    false_positives: float = 0.1        # mean false boxes per frame (Poisson)
    fp_size: List[float] = _list(0.05, 0.2)
    tp_score: List[float] = _list(0.8, 1.0)
    fp_score: List[float] = _list(0.2, 0.6)
    cls_score: List[float] = _list(0.9, 1.0)
    fuse: FuseConfig = field(default_factory=FuseConfig)


@dataclass
class ClassicalPerception:
    """perception=classical: rendered pixels -> OpenCV detection -> classical masks -> mask-tight boxes."""

    backend: str = MISSING
    segment: bool = True
    max_det: int = 16
    render: RenderConfig = field(default_factory=RenderConfig)
    fuse: FuseConfig = field(default_factory=FuseConfig)


@dataclass
class NanoPerception:
    """perception=nano: rendered pixels -> the nano detector and its instance masks -> fusion."""

    backend: str = MISSING
    weights: Optional[str] = None       # null: tracking_rl/perception/weights/nano.pt; or a file from
    #                                     python -m tracking_rl.perception_train
    segment: bool = True
    max_det: int = 16
    conf: float = 0.25                  # score threshold, P(object) * P(class)
    iou: float = 0.6                    # NMS IoU
    mask_size: int = 28
    # fuse.mode box (seed 000 sec. 3.1.2): on the validation frames no fused score beat the detector's own at equal
    # false positives (README, Results), so the chain keeps C; the masks tighten the box
    fuse: FuseConfig = field(default_factory=FuseConfig)
    render: RenderConfig = field(default_factory=RenderConfig)


@dataclass
class UltralyticsPerception:
    """perception=ultralytics: your own ultralytics YOLOv8 detect / segment weights -> fusion."""

    backend: str = MISSING
    weights: Optional[str] = None       # required: your YOLOv8 .pt checkpoint (e.g. runs/segment/train/weights/best.pt)
    segment: bool = True                # use the mask head of a -seg model; a detect model gives no masks either way
    max_det: int = 16
    conf: float = 0.25                  # confidence threshold (YOLOv8: best class probability; obj_prob = conf)
    iou: float = 0.7                    # NMS IoU (ultralytics' default)
    imgsz: Any = None                   # inference size, int or [h, w]; null: the size the checkpoint was trained at
    mask_size: int = 28
    device: str = "cpu"                 # ultralytics device string: cpu | cuda:0 | 0
    fuse: FuseConfig = field(default_factory=lambda: FuseConfig(mode="weighted", mask_threshold=0.5))
    render: RenderConfig = field(default_factory=RenderConfig)


# ---------------------------------------------------------------------------------------------------- algo=
@dataclass
class TargetNetConfig:
    kind: str = "soft"                  # hard: copy every `interval` updates; soft: Polyak with tau
    tau: float = 0.005
    interval: int = 1


@dataclass
class DQNAlgo:
    """The DQN family (algo=dqn | ddqn | dddqn)."""

    name: str = MISSING
    _target_: str = "tracking_rl.agents.value.ValueAgent"  # the Agent class of the family
    double: bool = False
    dueling: bool = False
    gamma: float = 0.99
    lr: float = 1.0e-4
    hidden: List[int] = _list(128, 128)
    loss_function: str = "smooth_l1"
    grad_clip: float = 10.0             # the gradient norm bound of each update; 0: no clipping
    eps_init: float = 1.0
    eps_end: float = 0.05               # final exploration epsilon
    eps_anneal_frames: int = 20_000
    # n-step TD target: r_t + ... + gamma^(k-1) r_(t+k-1) + gamma^k (1 - terminated) max Q'(s_(t+k)), k <= n_step,
    # cut at a done and at the end of a collected batch (tracking_rl/agents/buffers.py, n_step_transitions). 1: one-step
    n_step: int = 1
    target: TargetNetConfig = field(default_factory=lambda: TargetNetConfig(kind="hard", interval=500))
    privileged_critic: bool = False     # refused (true): the Q network is the policy, no separate critic to give it
    # the Q network's (and its target's) observation over running statistics of every collected frame, updated before
    # each batch's updates; the buffer keeps raw observations (tracking_rl/agents/normalization.py)
    normalize_obs: bool = False


@dataclass
class NoiseConfig:
    """Exploration noise added to the actor's action."""

    kind: str = "gaussian"              # gaussian | ou (Ornstein-Uhlenbeck)
    scale: float = 0.2                  # std (gaussian) or sigma (ou), annealed by the factor sigma_init -> sigma_end
    sigma_init: float = 1.0
    sigma_end: float = 0.25
    anneal_frames: int = 30_000
    theta: float = 0.15
    # [low, high]: gaussian only; each env's std is drawn from U[low, high] at the start of each of its episodes and
    # replaces `scale` (the sigma_init -> sigma_end factor still multiplies; tracking_rl/agents/exploration.py).
    # null: one std, `scale`, for every env
    scale_range: Optional[List[float]] = None


@dataclass
class DDPGAlgo:
    """The DDPG family (algo=ddpg | td3 | per_ddpg)."""

    name: str = MISSING
    _target_: str = "tracking_rl.agents.actor_critic.ActorCriticAgent"  # the Agent class of the family
    td3: bool = False
    gamma: float = 0.99
    actor_lr: float = 3.0e-4
    critic_lr: float = 1.0e-3
    hidden: List[int] = _list(128, 128)
    loss_function: str = "smooth_l1"    # Huber: the -100 of a lost target would dominate a squared loss
    grad_clip: float = 10.0             # the gradient norm bound of each optimizer's step; 0: no clipping
    # actions are normalised to [-1, 1] (NormalizedActionTransform): noise values are fractions of the range
    policy_noise: float = 0.2           # TD3 target-policy smoothing std
    noise_clip: float = 0.5
    policy_delay: int = 2
    # the actor's output layer starts at zero, so its first action is 0 (mid-range): with task.residual the agent
    # starts as the law it corrects (residual policy learning's initialisation); false: torchrl's default init
    zero_init: bool = False
    # critic burn-in: the first critic_warmup updates step the critic (and the targets) alone, the actor stays as
    # initialised; with zero_init and task.residual the critic first learns the law's values, so the actor's first
    # gradients are not those of a random critic (the residual's remedy for a policy that degrades the law). 0: off
    critic_warmup: int = 0
    # the critic also reads the simulator's truth, ("privileged", "state") (tracking_rl/transforms/privileged.py)
    privileged_critic: bool = False
    # n-step TD target with gamma^k on the bootstrap, k <= n_step steps merged (cut at a done and at the end of a
    # collected batch; tracking_rl/agents/buffers.py, n_step_transitions). 1: the one-step target
    n_step: int = 1
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    target: TargetNetConfig = field(default_factory=TargetNetConfig)
    # the actor's and critics' (and their targets') observation over running statistics of every collected frame,
    # updated before each batch's updates; a privileged critic's privileged state is not normalised; the buffer keeps
    # raw observations (tracking_rl/agents/normalization.py)
    normalize_obs: bool = False


@dataclass
class PPOAlgo:
    """The on-policy family (algo=ppo): PPO's clipped surrogate on GAE advantages (tracking_rl/agents/ppo.py), on a
    bounded continuous action (a tanh-squashed Gaussian) or a categorical one (a softmax over the task's actions).
    A rollout is collector.frames_per_batch frames (env.num_envs x T); collector.init_random_frames,
    collector.learning_starts, optim.batch_size, optim.updates_per_batch and buffer.* are the off-policy families'."""

    name: str = MISSING
    _target_: str = "tracking_rl.agents.ppo.PPOAgent"  # the Agent class of the family
    gamma: float = 0.99
    gae_lambda: float = 0.95
    lr: float = 3.0e-4
    lr_anneal: bool = True              # the learning rate falls linearly to 0 over collector.total_frames
    hidden: List[int] = _list(64, 64)
    loss_function: str = "l2"           # the value loss
    grad_clip: float = 0.5              # the gradient norm bound of each update; 0: no clipping
    clip_epsilon: float = 0.2
    clip_anneal: bool = False           # the clip range falls linearly to 0 over collector.total_frames (as lr_anneal's
    #                                     rate: Stable-Baselines3's linear schedule, the RL Zoo's lin_ values)
    epochs: int = 10                    # passes over each rollout
    minibatches: int = 4                # minibatches a pass (a divisor of collector.frames_per_batch)
    entropy_coef: float = 0.0
    critic_coef: float = 0.5
    normalize_advantage: bool = True    # per minibatch
    normalize_obs: bool = False         # the actor's and critic's observation over running statistics (RunningNorm)
    target_kl: Optional[float] = None   # stop a rollout's epochs once the approximate KL exceeds 1.5 x this; null: off
    init_log_std: float = 0.0           # the Gaussian's log std before tanh, learned, state independent (a
    #                                     continuous action; a categorical one starts near uniform)
    privileged_critic: bool = False     # the value network also reads ("privileged", "state"), the actor not


# ------------------------------------------------------------------------------------ buffer=, logger=, data=
@dataclass
class UniformBuffer:
    kind: str = MISSING
    size: int = 200_000


@dataclass
class PrioritizedBuffer:
    """Proportional prioritized replay (Schaul et al., 2016): P(i) = p_i^alpha / sum_k p_k^alpha, p_i = |delta_i| +
    eps, importance weights w_i = (N P(i))^-beta used by the loss."""

    kind: str = MISSING
    size: int = 200_000
    alpha: float = 0.6                  # in [0, 1]
    beta: float = 0.4                   # in [0, 1]
    eps: float = 1.0e-6                 # > 0


@dataclass
class LoggerConfig:
    backend: str = MISSING              # csv | none | tensorboard | wandb | mlflow (metrics.csv is always written)
    project: str = "tracking-rl"
    # every this many frames, one validation episode as a video through the logger's log_video and into
    # <run>/videos/train/ (0: none; the UAV tasks)
    video_every_frames: int = 0


@dataclass
class DataConfig:
    """data=uavdt (and the keys every data set has): task=mot on a data set on disk (data.root=PATH)."""

    format: str = MISSING
    root: Optional[str] = None
    train_split: str = "train"
    eval_split: str = "test"
    sequences: Optional[List[str]] = None   # a list of sequence names, or all of the split
    detections: Optional[str] = None    # det: each sequence's det/det.txt; detector: the chain's; or a directory
    #                                     of <seq>.txt detection files (MOTChallenge detection layout)
    image_size: Optional[List[int]] = None  # [W, H] when the frames are not on disk


@dataclass
class ClassesDataConfig(DataConfig):
    """data=mot17 | visdrone: a data set with a choice of evaluated classes."""

    classes: Optional[List[int]] = None


# ---------------------------------------------------------------------------------------------------- controller
@dataclass
class PIDAxis:
    """One axis of policy=pid: u = Z (kp e + ki I + kd de/dt), Z the depth from the altimeter (gains in 1/s)."""

    kp: float = MISSING
    ki: float = MISSING
    kd: float = MISSING


@dataclass
class PIDController:
    """policy=pid (tracking_rl.agents.classical.PIDPolicy): x, y on the normalised image coordinates of the box
    centre, z on the area error e_a; conditional integration and |I| <= i_limit (anti-windup).

    The defaults are preset=ideal's gains, tuned on the validation episodes (eval.val_seed, 20 episodes, objective
    mean_return) with 12 Optuna TPE trials: python -m tracking_rl.evaluate -m experiment=tune_pid -> best of 12:
    validation mean_return 137.91 (y follows x). The other presets bring their own (conf/preset/)."""

    x: PIDAxis = field(default_factory=lambda: PIDAxis(kp=6.39, ki=1.97, kd=0.153))
    y: PIDAxis = field(default_factory=lambda: PIDAxis(kp=6.39, ki=1.97, kd=0.153))
    z: PIDAxis = field(default_factory=lambda: PIDAxis(kp=0.974, ki=0.0, kd=0.0))
    i_limit: float = 0.270              # bound of each axis' integral (normalised error x s)


@dataclass
class IBVSController:
    """policy=ibvs (tracking_rl.agents.classical.IBVSPolicy): v_c = -gain L^+ e (Chaumette & Hutchinson 2006)."""

    # lambda (1/s): the ideal error decays as exp(-lambda t). preset=ideal's gain, tuned as PIDController's:
    # python -m tracking_rl.evaluate -m experiment=tune_ibvs -> best of 12: validation mean_return 137.59
    gain: float = 6.00
    derotate: bool = False              # body-fixed camera: re-project the features by the attitude estimate
    #                                     ("sensing", "attitude") into a level camera (no effect on a gimbal)


@dataclass
class DodgeKFController:
    """policy=dodge_kf (tracking_rl.agents.dodge_kf.DodgeKFPolicy, task=occlusion): the scripted dodge law on the
    Kalman estimate of the target and the occluder discs (what the t_occ features use), never the ground truth:
    v_xy = gain (p + Delta - C_xy) + v, Delta the offset that puts p + lookahead v margin metres outside each shadow.
    The gains are the privileged dodge's: experiment=tune_dodge_kf's best trial (validation mean_return 61.1) scored
    below them (66.8) on the same validation episodes (docs/occlusion.md)."""

    gain: float = 1.0                   # > 0 (1/s): the pull of the camera towards the estimated target plus offset
    margin: float = 1.0                 # >= 0 (m): how far outside a disc's shadow the predicted target is kept
    lookahead: float = 1.0              # >= 0 (s): the target is predicted this far ahead on its estimated velocity
    max_offset: float = 0.6             # >= 0: the offset's bound per axis, in altitudes (image half-widths at hfov 90)


@dataclass
class ControllerConfig:
    """tracking_rl.evaluate policy=pid | ibvs | dodge_kf: the classical controllers' gains and limits (the action
    limits are env.uav.v_max_xy / v_max_z)."""

    pid: PIDController = field(default_factory=PIDController)
    ibvs: IBVSController = field(default_factory=IBVSController)
    dodge_kf: DodgeKFController = field(default_factory=DodgeKFController)


# ---------------------------------------------------------------------------------------------------- the apps
@dataclass
class DropoutConfig:
    """sensing.dropout: a Gilbert-Elliott channel that loses whole frames of detections in bursts (off: p_enter 0)."""

    p_enter: float = 0.0                # per frame, good -> bad
    p_exit: float = 0.5                 # per frame, bad -> good (a bad spell lasts 1 / p_exit frames on average)
    miss_bad: float = 1.0               # probability that a frame captured in the bad state loses its detections


@dataclass
class SensingConfig:
    """sensing: between the detector and the state, for the UAV tasks (ibvs, occlusion); tracking_rl/transforms/sensing.py."""

    latency: int = 0                    # perception latency: the state at frame t is built from frame t - latency
    dropout: DropoutConfig = field(default_factory=DropoutConfig)
    attitude_noise_deg: float = 0.0     # the attitude estimate ("sensing", "attitude"): white noise per frame (std)
    attitude_bias_deg: float = 0.0      # and a bias per episode (std per axis)


@dataclass
class Config:
    """conf/config.yaml: python -m tracking_rl.train | evaluate | report."""

    seed: int = 0
    device: str = "cpu"                 # cpu | cuda | cuda:N
    threads: int = 1                    # torch intra-op threads (same count -> same numbers; 1 is fastest here)
    resume: bool = False                # continue from <run dir>/checkpoints/last.pt (hydra.run.dir = the killed run's)
    # replace the outputs of a finished or started run directory; without it a run refuses to write into one,
    # use resume=true to continue
    overwrite: bool = False
    progress: bool = True               # tqdm bar
    objective: str = "mean_return"      # the eval.json key a sweeper optimises
    tuned: Optional[str] = None         # the study that tuned the settings (conf/tuned/<task>_<algo>_<buffer>_<preset>.yaml;
    #                                     rl-zoo/<algo>/<env id>: the RL Zoo's, experiment=zoo_<algo>_<env>)
    ablation: Optional[str] = None      # what an ablation switched off: ablate=NAME (conf/ablate/, a preset's
    #                                     disturbance) or recipe_off=NAME (conf/recipe_off/, a part of the PPO recipe)
    checkpoint: Optional[str] = None    # tracking_rl.evaluate: the checkpoint to evaluate
    policy: Optional[str] = None        # tracking_rl.evaluate: or a scripted reference instead, follow | dodge, or a
    #                                     classical controller, pid | ibvs | dodge_kf (its gains: controller)
    env: EnvConfig = field(default_factory=EnvConfig)
    video: VideoConfig = field(default_factory=VideoConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    checkpointing: CheckpointingConfig = field(default_factory=CheckpointingConfig)
    log: LogConfig = field(default_factory=LogConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    preset: str = "ideal"               # the name of the preset=ideal|realistic|hard (conf/preset/) that set env.uav,
    #                                     env.camera.mount, env.wind and sensing; each preset file writes it
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    # the groups: each option brings its own schema (GROUP_SCHEMAS below) in its defaults list
    task: Any = MISSING
    scene: Any = MISSING
    perception: Any = MISSING
    buffer: Any = MISSING
    algo: Any = MISSING
    logger: Any = MISSING
    data: Any = None                    # task=mot: a data set on disk instead of the simulator (data=mot17 ...)


@dataclass
class _MOTEvaluateKeys:
    tracker: Any = "bytetrack"          # rl | bytetrack | supervision, or a list: tracker=[rl,bytetrack,supervision]
    motmetrics: bool = True             # also py-motmetrics' overall MOTA / MOTP / IDF1 / IDSW in eval.json


#: conf/mot_evaluate.yaml (python -m tracking_rl.mot_evaluate): Config's keys plus tracker and motmetrics. It is
#: merged after ``config`` in that file's defaults list (a schema merged onto a config must be a subclass of its
#: type), so Config's fields are MISSING here: a MISSING value does not replace the one ``config`` composed
#: (the options chosen there, data=..., experiment=...).
MOTEvaluateConfig = dataclasses.make_dataclass(
    "MOTEvaluateConfig",
    [(f.name, f.type, field(default=MISSING)) for f in dataclasses.fields(Config)]
    + [(f.name, f.type, field(default=f.default)) for f in dataclasses.fields(_MOTEvaluateKeys)],
    bases=(Config,),
)
MOTEvaluateConfig.__module__ = __name__  # the annotations are resolved in this module


# ---------------------------------------------------------------------------------------------------- perception_train
@dataclass
class PerceptionTrainData:
    """perception_train's data: rendered, labelled frames (tracking_rl.perception.dataset.render_dataset)."""

    train_frames: int = 10_000          # per image size
    val_frames: int = 256
    sizes: List[List[int]] = field(default_factory=lambda: [[128, 128], [128, 96]])  # width x height; the first
    #                                     width is the model's scale (input_width)
    targets: List[int] = _list(1, 12)   # targets a frame, and occluder discs: up to the crowded held-out set's
    occluders: List[int] = _list(0, 7)  # 12 and 7 (1-10 and 0-3 until the weights of 2026-12-25)
    altitude: List[float] = _list(5.0, 25.0)
    min_visible_px: int = 20


@dataclass
class NanoModelConfig:
    """perception_train's model: tracking_rl.perception.nano.NanoDetSeg."""

    num_classes: int = 1
    width: int = 16
    num_protos: int = 8


@dataclass
class BlurConfig:
    """Gaussian blur of a share of the frames (defocus, motion), which the renderer does not draw."""

    prob: float = 0.3
    sigma: List[float] = _list(0.5, 1.5)   # std range, pixels


@dataclass
class PerceptionTrainOptim:
    """perception_train's optimisation and loss."""

    epochs: int = 20                    # passes over the training frames
    batch_size: int = 32
    lr: float = 0.004                   # AdamW: a linear warm-up over warmup_steps, then a cosine decay
    weight_decay: float = 0.0005
    warmup_steps: int = 200
    grad_clip: float = 10.0             # gradient norm bound
    flip: bool = True                   # random horizontal and vertical flips
    blur: BlurConfig = field(default_factory=BlurConfig)
    log_every: int = 100                # steps between progress lines
    # tracking_rl.perception.loss.detection_loss: the box and mask terms' weights, the centre sampling radius
    box_gain: float = 5.0
    mask_gain: float = 2.0
    radius: float = 2.5


@dataclass
class PerceptionTrainEval:
    """perception_train's validation after each epoch."""

    iou: float = 0.6                    # the validation predictor's NMS IoU (its score threshold: 0.001, for mAP)
    max_det: int = 32                   # detections per frame
    score_threshold: float = 0.5        # operating point of the TP / FP / FN counts


@dataclass
class PerceptionTrainConfig:
    """conf/perception_train.yaml: python -m tracking_rl.perception_train, the nano detector + masks on rendered,
    labelled frames."""

    seed: int = 0
    threads: int = 2
    out: Optional[str] = None           # the weights file; null: <run dir>/nano.pt
    overwrite: bool = False             # replace the outputs of a finished or started run directory; without it a
    #                                     run refuses to write into one
    data: PerceptionTrainData = field(default_factory=PerceptionTrainData)
    model: NanoModelConfig = field(default_factory=NanoModelConfig)
    train: PerceptionTrainOptim = field(default_factory=PerceptionTrainOptim)
    eval: PerceptionTrainEval = field(default_factory=PerceptionTrainEval)


#: (group, name, node): the option schemas, stored as ``schema/<group>/<name>``; an option names its schema first in
#: its defaults list: ``defaults: [/schema/algo/ddpg@_here_, _self_]``
GROUP_SCHEMAS = (
    ("task", "ibvs", IBVSTask),
    ("task", "occlusion", OcclusionTask),
    ("task", "gym", GymTask),
    ("task", "mot", MOTTask),
    ("scene", "targets", TargetsScene),
    ("scene", "occluders", OccludersScene),
    ("scene", "mot", MOTScene),
    ("perception", "oracle", OraclePerception),
    ("perception", "classical", ClassicalPerception),
    ("perception", "nano", NanoPerception),
    ("perception", "ultralytics", UltralyticsPerception),
    ("algo", "dqn", DQNAlgo),
    ("algo", "ddpg", DDPGAlgo),
    ("algo", "ppo", PPOAlgo),
    ("buffer", "uniform", UniformBuffer),
    ("buffer", "prioritized", PrioritizedBuffer),
    ("logger", "logger", LoggerConfig),
    ("data", "data", DataConfig),
    ("data", "classes_data", ClassesDataConfig),
)


def register() -> None:
    """Store the schema in Hydra's ConfigStore (idempotent; done on import): ``base_config`` and
    ``base_mot_evaluate`` and ``base_perception_train`` for the primary configs, ``schema/<group>/<name>`` for the
    group options."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(name="base_mot_evaluate", node=MOTEvaluateConfig)
    cs.store(name="base_perception_train", node=PerceptionTrainConfig)
    for group, name, node in GROUP_SCHEMAS:
        cs.store(group=f"schema/{group}", name=name, node=node)
    # ${runner:${policy},${algo.name}} in the run and job directory names (conf/config.yaml): what runs, the
    # scripted or classical policy when there is one, else the trained algorithm
    OmegaConf.register_new_resolver("runner", lambda policy, algo: policy or algo, replace=True)


register()
