# Any gymnasium task through TorchRL's GymEnv: task=gym task.env_id=CartPole-v1
name: gym
env_id: CartPole-v1
max_episode_steps: 500         # evaluation horizon
action_levels: 5               # DQN family on a continuous task: levels per action axis
