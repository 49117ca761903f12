"""The simulator (``World``), its TorchRL environment (``UAVTrackingEnv``) and a gymnasium view of the task.

Importing ``envs`` registers the gymnasium id ``TrackingRL/IBVS-v0`` (``envs.gym_wrapper.UAVTrackingGymEnv``).
"""


def _register_gymnasium() -> None:
    try:
        import gymnasium
    except ImportError:  # gymnasium is optional for the simulator itself
        return
    env_id = "TrackingRL/IBVS-v0"
    if env_id not in gymnasium.registry:  # re-import / reload must not re-register (gymnasium warns)
        # no max_episode_steps: the env truncates itself at env.max_steps, which overrides may change
        gymnasium.register(id=env_id, entry_point="envs.gym_wrapper:UAVTrackingGymEnv")


_register_gymnasium()
