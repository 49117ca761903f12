"""The RL Baselines3 Zoo pairs (``experiment=zoo_<algo>_<env>``, ``experiment=zoo``; docs/zoo.md): each config
holds the Zoo's hyperparameters for its pair, mapped onto this project's keys by the rules of docs/zoo.md.

``ZOO`` is the Zoo's ``hyperparams/<algo>.yml`` entry of each pair as published (DLR-RM/rl-baselines3-zoo at
22e3ff2450fd92033f7f032915e1f64894a09584; the files last changed in eec15dc), ``SB3`` the Stable-Baselines3
defaults (DLR-RM/stable-baselines3, the algorithms' constructors) that an entry leaves out, ``BENCHMARK`` the Zoo's
``benchmark.md`` rows. :func:`expected` derives this project's values from them; each config, composed as the apps
compose it and passing their start-up check, must hold exactly those values.
"""
from __future__ import annotations

import math

import pytest
from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.initialize import get_gh_backup, restore_gh_from_backup
from omegaconf import OmegaConf

from tracking_rl.experiment.validate import validate
from tracking_rl.tasks.gymnasium import CONFIG_DIR

#: hyperparams/<algo>.yml, the pair's entry (policy: MlpPolicy everywhere; policy_kwargs' net_arch as net_arch)
ZOO = {
    "dqn_cartpole": dict(algo="dqn", env_id="CartPole-v1", n_timesteps=5e4, learning_rate=2.3e-3, batch_size=64,
                         buffer_size=100000, learning_starts=1000, gamma=0.99, target_update_interval=10,
                         train_freq=256, gradient_steps=128, exploration_fraction=0.16, exploration_final_eps=0.04,
                         net_arch=[256, 256]),
    "dqn_acrobot": dict(algo="dqn", env_id="Acrobot-v1", n_timesteps=1e5, learning_rate=6.3e-4, batch_size=128,
                        buffer_size=50000, learning_starts=0, gamma=0.99, target_update_interval=250, train_freq=4,
                        gradient_steps=-1, exploration_fraction=0.12, exploration_final_eps=0.1,
                        net_arch=[256, 256]),
    "dqn_mountaincar": dict(algo="dqn", env_id="MountainCar-v0", n_timesteps=1.2e5, learning_rate=4e-3,
                            batch_size=128, buffer_size=10000, learning_starts=1000, gamma=0.98,
                            target_update_interval=600, train_freq=16, gradient_steps=8, exploration_fraction=0.2,
                            exploration_final_eps=0.07, net_arch=[256, 256]),
    "td3_pendulum": dict(algo="td3", env_id="Pendulum-v1", n_timesteps=20000, gamma=0.98, buffer_size=200000,
                         learning_starts=10000, noise_type="normal", noise_std=0.1, gradient_steps=1, train_freq=1,
                         learning_rate=1e-3, net_arch=[400, 300]),
    "ddpg_pendulum": dict(algo="ddpg", env_id="Pendulum-v1", n_timesteps=20000, gamma=0.98, buffer_size=200000,
                          learning_starts=10000, noise_type="normal", noise_std=0.1, gradient_steps=1, train_freq=1,
                          learning_rate=1e-3, net_arch=[400, 300]),
    "td3_mountaincarcontinuous": dict(algo="td3", env_id="MountainCarContinuous-v0", n_timesteps=300000,
                                      noise_type="ornstein-uhlenbeck", noise_std=0.5, gradient_steps=1, train_freq=1,
                                      learning_rate=1e-3, batch_size=256, net_arch=[400, 300]),
    "ppo_cartpole": dict(algo="ppo", env_id="CartPole-v1", n_envs=8, n_timesteps=1e5, n_steps=32, batch_size=256,
                         gae_lambda=0.8, gamma=0.98, n_epochs=20, ent_coef=0.0, learning_rate="lin_0.001",
                         clip_range="lin_0.2"),
    "ppo_mountaincarcontinuous": dict(algo="ppo", env_id="MountainCarContinuous-v0", normalize=True, n_envs=1,
                                      n_timesteps=20000, batch_size=256, n_steps=8, gamma=0.9999,
                                      learning_rate=7.77e-05, ent_coef=0.00429, clip_range=0.1, n_epochs=10,
                                      gae_lambda=0.9, max_grad_norm=5, vf_coef=0.19, use_sde=True,
                                      log_std_init=-3.29, ortho_init=False),
}
#: Stable-Baselines3's defaults for what an entry leaves out (n_envs: the Zoo's default)
SB3 = {
    "dqn": dict(n_envs=1, exploration_initial_eps=1.0, max_grad_norm=10, tau=1.0, loss="smooth_l1", double=False),
    "td3": dict(n_envs=1, learning_rate=1e-3, buffer_size=1_000_000, learning_starts=100, batch_size=256, tau=0.005,
                gamma=0.99, policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5, loss="l2",
                max_grad_norm=None, noise_theta=0.15),
    "ddpg": dict(n_envs=1, learning_rate=1e-3, buffer_size=1_000_000, learning_starts=100, batch_size=256, tau=0.005,
                 gamma=0.99, loss="l2", max_grad_norm=None),
    "ppo": dict(n_envs=1, learning_rate=3e-4, n_steps=2048, batch_size=64, n_epochs=10, gamma=0.99, gae_lambda=0.95,
                clip_range=0.2, ent_coef=0.0, vf_coef=0.5, max_grad_norm=0.5, normalize=False, loss="l2",
                normalize_advantage=True, net_arch=[64, 64]),
}
#: benchmark.md: mean_reward, std_reward, n_timesteps (one trained run each)
BENCHMARK = {
    "dqn_cartpole": (500.000, 0.000, "50k"), "dqn_acrobot": (-76.639, 11.752, "100k"),
    "dqn_mountaincar": (-100.849, 9.925, "120k"), "td3_pendulum": (-151.855, 90.227, "20k"),
    "ddpg_pendulum": (-152.099, 94.282, "20k"), "td3_mountaincarcontinuous": (93.483, 0.075, "300k"),
    "ppo_cartpole": (500.000, 0.000, "100k"), "ppo_mountaincarcontinuous": (88.343, 2.572, "20k"),
}
#: gymnasium's TimeLimit of each id (the Zoo's envs: gymnasium.make's)
TIME_LIMIT = {"CartPole-v1": 500, "Acrobot-v1": 500, "MountainCar-v0": 200, "Pendulum-v1": 200,
              "MountainCarContinuous-v0": 999}


def _rate(value) -> tuple[float, bool]:
    """A Zoo rate and whether it is annealed: ``lin_X`` falls linearly from X to 0."""
    if isinstance(value, str) and value.startswith("lin_"):
        return float(value[4:]), True
    return float(value), False


def expected(pair: str) -> dict:
    """This project's keys and values for the Zoo's hyperparameters of ``pair`` (docs/zoo.md, the mapping)."""
    z = {**SB3[ZOO[pair]["algo"]], **ZOO[pair]}
    algo, n = z["algo"], int(z["n_envs"])
    out = {"algo.name": algo, "task.name": "gym", "task.env_id": z["env_id"],
           "task.max_episode_steps": TIME_LIMIT[z["env_id"]], "env.num_envs": n,
           "tuned": f"rl-zoo/{algo}/{z['env_id']}", "eval.select": "last", "eval.episodes": 100}
    if algo == "ppo":
        rollout = n * int(z["n_steps"])
        lr, lr_anneal = _rate(z["learning_rate"])
        clip, clip_anneal = _rate(z["clip_range"])
        out.update({
            # SB3 runs whole rollouts until n_timesteps is reached
            "collector.total_frames": math.ceil(z["n_timesteps"] / rollout) * rollout,
            "collector.frames_per_batch": rollout,
            # SB3 takes a rollout in minibatches of batch_size (one, of all of it, when batch_size is larger)
            "algo.minibatches": max(rollout // int(z["batch_size"]), 1), "algo.epochs": z["n_epochs"],
            "algo.gamma": z["gamma"], "algo.gae_lambda": z["gae_lambda"], "algo.lr": lr, "algo.lr_anneal": lr_anneal,
            "algo.clip_epsilon": clip, "algo.clip_anneal": clip_anneal, "algo.entropy_coef": z["ent_coef"],
            "algo.critic_coef": z["vf_coef"], "algo.grad_clip": z["max_grad_norm"],
            "algo.normalize_obs": z["normalize"], "algo.loss_function": z["loss"],
            "algo.normalize_advantage": z["normalize_advantage"],
            "algo.hidden": z["net_arch"],
        })
        if "log_std_init" in z:
            out["algo.init_log_std"] = z["log_std_init"]
        return out
    rollout = n * int(z["train_freq"])
    out.update({
        "collector.total_frames": math.ceil(z["n_timesteps"] / rollout) * rollout,
        "collector.frames_per_batch": rollout,
        # SB3 acts uniformly at random until learning_starts, and learns from then on; the collector acts at random
        # for whole rollouts (learning_starts rounded up to one)
        "collector.init_random_frames": math.ceil(z["learning_starts"] / rollout) * rollout,
        "collector.learning_starts": z["learning_starts"],
        "optim.batch_size": z["batch_size"], "buffer.kind": "uniform", "buffer.size": z["buffer_size"],
        # gradient_steps -1: as many as the rollout's env steps
        "optim.updates_per_batch": rollout if z["gradient_steps"] == -1 else z["gradient_steps"],
        "algo.gamma": z["gamma"], "algo.hidden": z["net_arch"], "algo.loss_function": z["loss"],
        # 0: no clipping (SB3's TD3 and DDPG clip none)
        "algo.grad_clip": z["max_grad_norm"] or 0.0,
    })
    if algo == "dqn":
        updates = out["optim.updates_per_batch"]
        out.update({
            "algo.lr": z["learning_rate"], "algo.double": z["double"], "algo.dueling": False,
            "algo.eps_init": z["exploration_initial_eps"], "algo.eps_end": z["exploration_final_eps"],
            "algo.eps_anneal_frames": round(z["exploration_fraction"] * z["n_timesteps"]),
            # SB3 copies (tau 1.0) every target_update_interval env steps, but its network changes only at the end
            # of each rollout: a copy every max(interval, rollout) steps' worth of updates
            "algo.target.kind": "hard" if z["tau"] == 1.0 else "soft",
            "algo.target.interval": max(z["target_update_interval"], rollout) * updates // rollout,
        })
        return out
    noise = {"normal": "gaussian", "ornstein-uhlenbeck": "ou"}[z["noise_type"]]
    out.update({
        "algo.td3": algo == "td3", "algo.actor_lr": z["learning_rate"], "algo.critic_lr": z["learning_rate"],
        "algo.target.kind": "soft", "algo.target.tau": z["tau"],
        "algo.noise.kind": noise, "algo.noise.scale": z["noise_std"],
        # a constant noise: no annealing factor
        "algo.noise.sigma_init": 1.0, "algo.noise.sigma_end": 1.0, "algo.noise.scale_range": None,
        "algo.n_step": 1, "algo.normalize_obs": False,
    })
    if algo == "td3":
        out.update({"algo.policy_delay": z["policy_delay"], "algo.policy_noise": z["target_policy_noise"],
                    "algo.noise_clip": z["target_noise_clip"]})
    if noise == "ou":
        out["algo.noise.theta"] = z["noise_theta"]
    return out


def compose_with_hydra(*overrides: str):
    """conf/config.yaml composed with ``overrides`` and its ``hydra`` node (the sweeper's parameters)."""
    backup = get_gh_backup()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(version_base="1.3", config_dir=str(CONFIG_DIR)):
            return hydra_compose(config_name="config", overrides=list(overrides), return_hydra_config=True)
    finally:
        restore_gh_from_backup(backup)


def test_the_tables_cover_the_same_pairs():
    assert set(ZOO) == set(BENCHMARK) == {p.stem.removeprefix("zoo_")
                                          for p in (CONFIG_DIR / "experiment").glob("zoo_*.yaml")}
    assert {p.stem for p in (CONFIG_DIR / "zoo").glob("*.yaml")} == set(ZOO)


@pytest.mark.parametrize("pair", sorted(ZOO))
def test_each_pair_holds_the_zoos_hyperparameters(compose, pair):
    cfg = compose(f"experiment=zoo_{pair}")
    validate(cfg)
    want = expected(pair)
    got = {key: OmegaConf.select(cfg, key) for key in want}
    got = {k: OmegaConf.to_container(v) if OmegaConf.is_config(v) else v for k, v in got.items()}
    assert got == want


@pytest.mark.parametrize("pair", ["td3_pendulum", "ddpg_pendulum", "td3_mountaincarcontinuous"])
def test_no_tuned_ibvs_settings_reach_a_pair(pair):
    """``override /tuned: null``: conf/tuned/ibvs_<algo>_uniform_ideal.yaml (the IBVS task's, which gym's own alias would load) is not loaded."""
    cfg = compose_with_hydra(f"experiment=zoo_{pair}")
    assert cfg.hydra.runtime.choices.get("tuned") is None
    assert compose_with_hydra(f"algo={pair.split('_')[0]}").hydra.runtime.choices.tuned.endswith("_uniform_ideal")


def test_experiment_zoo_sweeps_every_pair_with_three_seeds_and_shows_the_zoos_scores(compose):
    cfg = compose_with_hydra("experiment=zoo")
    params = cfg.hydra.sweeper.params
    assert params.zoo.split(",") == list(ZOO) and params.seed == "0,1,2"
    assert cfg.report.group_by == ["task.env_id", "algo.name", "tuned"] and cfg.report.reference.key == "tuned"
    values = OmegaConf.to_container(cfg.report.reference["values"])
    assert set(values) == {expected(p)["tuned"] for p in ZOO}
    for pair, (mean, std, steps) in BENCHMARK.items():
        assert values[expected(pair)["tuned"]] == f"{mean:.3f} +- {std:.3f} at {steps}"  # as published
    for pair in ZOO:  # a job of the sweep runs the pair's own experiment (the report apart)
        job, alone = (OmegaConf.to_container(compose(*overrides), resolve=True)
                      for overrides in (["experiment=zoo", f"zoo={pair}"], [f"experiment=zoo_{pair}"]))
        assert job.pop("report") != alone.pop("report")
        assert job == alone, pair
