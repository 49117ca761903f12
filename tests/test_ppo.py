"""The on-policy family, ``algo=ppo`` (tracking_rl/agents/ppo.py): its learning step, its known result on
Pendulum-v1, the ``ideal`` IBVS target at a small budget, resume after SIGKILL, and its meaningless pairs."""
import json

import pytest
import torch

from tracking_rl.agents import make_agent
from tracking_rl.agents.normalization import SharedNormInput
from tracking_rl.core.config import ConfigError
from tracking_rl.experiment.training import train
from tracking_rl.experiment.validate import validate
from tracking_rl.tasks import make_task

from test_train import TINY, assert_resumes_after_sigkill, run_app

PPO_IDEAL = ["eval.episodes=20", "collector.total_frames=327680", "eval.every_frames=163840",  # 4/5 of
             "checkpointing.every_frames=163840", "progress=false"]  # experiment=ibvs_ppo's 409600 frames
PPO_TINY = [o for o in TINY if not o.startswith(("collector.init_random_frames", "collector.learning_starts",
                                                   "optim."))]


def _agent_and_batch(compose, *overrides):
    cfg = compose("algo=ppo", *PPO_TINY, *overrides)
    validate(cfg)
    task = make_task(cfg)
    env = task.make_env(int(cfg.env.num_envs), seed=0)
    agent = make_agent(cfg.algo, env)
    agent.init_storage(cfg, env.device)
    with torch.no_grad():  # as the collector collects
        batch = env.rollout(10, agent.policy, break_when_any_done=False)  # [num_envs, T], time last
    return cfg, agent, batch


def test_a_rollout_is_learned_in_epochs_x_minibatches_steps_with_the_annealed_rate(compose):
    """GAE fills the advantages, then algo.epochs passes of algo.minibatches steps; the rate falls linearly with
    the frames already collected; every loss term is finite."""
    cfg, agent, batch = _agent_and_batch(compose, "algo.epochs=3", "algo.minibatches=4")
    before = [p.detach().clone() for p in agent.loss.parameters()]
    logs = agent.learn(batch, frames=batch.numel() * 2, total_frames=batch.numel() * 4)
    assert agent.num_updates == 3 * 4 and len(logs["loss_objective"]) == 12
    assert "advantage" in batch.keys() and "value_target" in batch.keys()
    assert all(torch.isfinite(torch.tensor(v)).all() for v in logs.values())
    assert agent.optimizers["ppo"].param_groups[0]["lr"] == pytest.approx(float(cfg.algo.lr) * (1 - 1 / 4))
    assert any(not torch.equal(a, b) for a, b in zip(before, agent.loss.parameters()))


def test_the_kl_stop_ends_a_rollouts_epochs_early(compose):
    """algo.target_kl: the first minibatch whose approximate KL exceeds 1.5 x target_kl ends the rollout's epochs."""
    _, agent, batch = _agent_and_batch(compose, "algo.epochs=10", "algo.minibatches=4", "algo.target_kl=1e-9",
                                       "algo.lr=0.01")
    logs = agent.learn(batch, frames=batch.numel(), total_frames=batch.numel())
    assert 1 <= agent.num_updates < 40
    assert logs["kl_approx"][-1] > 1.5e-9


@pytest.mark.parametrize("args,needle", [
    (["buffer=prioritized"], "buffer: expected uniform (the default: algo=ppo learns from its rollouts"),
    (["algo.minibatches=3"], "algo.minibatches: expected a divisor of collector.frames_per_batch=40"),
    (["algo.target_kl=0"], "algo.target_kl: expected null (no early stop) or a KL divergence > 0"),
    (["algo.gae_lambda=1.5"], "algo.gae_lambda: expected a GAE lambda in [0, 1]"),
])
def test_meaningless_ppo_settings_are_one_line_errors_naming_the_key(compose, args, needle):
    with pytest.raises(ConfigError) as err:
        validate(compose("algo=ppo", *PPO_TINY, *args))
    assert str(err.value).startswith(needle) and "\n" not in str(err.value)


def test_ppo_learns_pendulum(compose, tmp_path):
    """The known result: experiment=gym_pendulum_ppo's held-out mean return (10 episodes of 200 steps) reaches
    -250 at its budget (a random policy scores about -1200; RL Zoo's PPO -172 +- 100 at 1M steps)."""
    results = train(compose("experiment=gym_pendulum_ppo", "progress=false"), tmp_path)
    print(f"ppo Pendulum-v1: held-out mean return {results['mean_return']:.1f} at {results['train_frames']} frames")
    assert results["mean_return"] >= -250


def test_ppo_centres_the_ideal_target_and_evaluate_reproduces_it(tmp_path):
    """experiment=ibvs_ppo on the ideal preset at 4/5 of its budget (327680 frames): every held-out target is kept and
    most are centred; final.pt evaluated with the run's settings gives the run's eval.json."""
    run = tmp_path / "run"
    run_app("tracking_rl.train", "experiment=ibvs_ppo", *PPO_IDEAL, f"hydra.run.dir={run}")
    own = json.loads((run / "eval.json").read_text())
    print(f"ppo ideal: converged {own['converged_rate']}, lost {own['lost_rate']}, "
          f"median {own['convergence_time_median_s']} s at {own['train_frames']} frames")
    assert own["lost_rate"] == 0.0 and own["converged_rate"] >= 0.9
    run_app("tracking_rl.evaluate", f"checkpoint={run / 'checkpoints' / 'final.pt'}", f"hydra.run.dir={tmp_path / 'ev'}")
    again = json.loads((tmp_path / "ev" / "eval.json").read_text())
    assert again == {k: v for k, v in own.items() if k not in ("train_frames", "selected_frames")}


def test_a_killed_ppo_run_resumes_to_the_same_result(tmp_path):
    longer = [o for o in PPO_TINY if not o.startswith("collector.total_frames")] + ["collector.total_frames=1200"]
    assert_resumes_after_sigkill(tmp_path, "algo=ppo", *longer)


def test_normalize_obs_keeps_running_statistics_of_every_learned_rollout(compose):
    """algo.normalize_obs: after each rollout is learned from, the shared RunningNorm holds the mean and variance
    of every observation so far (the first rollout is learned with the identity); the loss's networks read the
    same statistics, and they are part of the state a checkpoint stores."""
    cfg, agent, first = _agent_and_batch(compose, "algo.normalize_obs=true", "algo.epochs=1", "algo.minibatches=2")
    assert torch.equal(agent.obs_norm(first["observation"]), first["observation"])  # identity before any update
    agent.learn(first, frames=first.numel(), total_frames=4 * first.numel())
    second = first.clone()
    second.set("observation", 2.0 * first["observation"] + 1.0)  # another rollout's observations
    agent.learn(second, frames=2 * first.numel(), total_frames=4 * first.numel())
    seen = torch.cat([first["observation"], second["observation"]]).reshape(-1, first["observation"].shape[-1])
    assert torch.allclose(agent.obs_norm.mean, seen.mean(0), atol=1e-5)
    assert torch.allclose(agent.obs_norm.var, seen.var(0, unbiased=False), atol=1e-4)
    assert agent.obs_norm.count.item() == seen.shape[0]
    nets = (agent.loss.actor_network, agent.loss.critic_network)
    readers = [m.norm for net in nets for m in net.modules() if isinstance(m, SharedNormInput)]
    assert len(readers) == 2 and all(r is agent.obs_norm for r in readers)  # the actor's and the critic's
    assert torch.equal(agent.state_dict()["obs_norm"]["mean"], agent.obs_norm.mean)  # what a checkpoint stores


def test_the_clip_range_falls_with_the_run_as_the_rate_does(compose):
    """algo.clip_anneal (the RL Zoo's lin_ clip ranges): the clip range is algo.clip_epsilon times the share of the
    run not collected before the rollout; off (the default) it stays."""
    for anneal, factor in ((True, 1 - 1 / 4), (False, 1.0)):
        cfg, agent, batch = _agent_and_batch(compose, f"algo.clip_anneal={str(anneal).lower()}", "algo.epochs=1",
                                             "algo.minibatches=2", "algo.clip_epsilon=0.2")
        agent.learn(batch, frames=batch.numel() * 2, total_frames=batch.numel() * 4)
        assert agent.loss.clip_epsilon.item() == pytest.approx(0.2 * factor)
        assert agent.optimizers["ppo"].param_groups[0]["lr"] == pytest.approx(float(cfg.algo.lr) * (1 - 1 / 4))


def test_ppo_on_a_categorical_action_samples_indices_and_evaluates_the_most_probable(compose):
    """A task whose action is categorical (CartPole-v1): the policy is a softmax over the actions (its logits the
    network's output), the collector gets action indices with their log-probabilities, the rollout is learned, and
    the evaluation's action is the most probable one."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    torch.manual_seed(0)
    cfg, agent, batch = _agent_and_batch(compose, "task=gym", "task.env_id=CartPole-v1", "algo.epochs=2",
                                         "algo.minibatches=2")
    action = batch["action"]
    assert action.dtype == torch.int64 and set(action.unique().tolist()) <= {0, 1} and action.shape == batch.shape
    assert batch["logits"].shape == (*batch.shape, 2) and "scale" not in batch.keys()
    dist = torch.distributions.Categorical(logits=batch["logits"])
    assert torch.allclose(batch[agent.loss.tensor_keys.sample_log_prob], dist.log_prob(action))
    logs = agent.learn(batch, frames=batch.numel(), total_frames=batch.numel() * 4)
    assert agent.num_updates == 2 * 2 and all(torch.isfinite(torch.tensor(v)).all() for v in logs.values())
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = agent.actor(batch[:, 0].select("observation"))
    assert torch.equal(td["action"], td["logits"].argmax(-1))


def test_an_older_ppo_checkpoint_ran_with_a_constant_clip_range(compose):
    """checkpoint.ADDED_KEYS: a PPO config saved before algo.clip_anneal existed loads (resumes, reports) with it
    false, the constant clip range it ran with."""
    from omegaconf import OmegaConf

    from tracking_rl.experiment.checkpoint import upgrade_config

    today = OmegaConf.to_container(compose("algo=ppo"), resolve=True)
    old = json.loads(json.dumps(today))
    del old["algo"]["clip_anneal"]
    assert upgrade_config(old) == today and today["algo"]["clip_anneal"] is False


def test_optim_compile_compiles_the_ppo_step_with_its_rate_in_a_tensor(compose):
    """``optim.compile=true`` for ``algo=ppo``: the gradient step (loss, backward, clipping, Adam) is wrapped by
    torch.compile, as the other families' steps are, and the learning rate is a tensor so that ``algo.lr_anneal``
    changes it in place instead of recompiling the step at every rollout (wrapping is lazy: nothing compiles here;
    the compiled step matched the eager one to 6e-8 on a minibatch of Pendulum-v1)."""
    cfg = compose("algo=ppo", *PPO_TINY)
    env = make_task(cfg).make_env(int(cfg.env.num_envs), seed=0)
    eager, compiled = make_agent(cfg.algo, env), make_agent(cfg.algo, env, compile=True)
    assert not hasattr(eager._ppo_step, "_torchdynamo_orig_callable")
    assert hasattr(compiled._ppo_step, "_torchdynamo_orig_callable")
    rate = compiled.optimizers["ppo"].param_groups[0]["lr"]
    assert isinstance(rate, torch.Tensor) and rate.item() == pytest.approx(float(cfg.algo.lr))
    assert isinstance(eager.optimizers["ppo"].param_groups[0]["lr"], float)
