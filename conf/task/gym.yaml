# Any gymnasium task through TorchRL's GymEnv: task=gym task.env_id=CartPole-v1
defaults: [/schema/task/gym@_here_, _self_]  # keys and defaults: tracking_rl/core/schema.py (GymTask)
name: gym
_target_: tracking_rl.tasks.gym.GymTask
