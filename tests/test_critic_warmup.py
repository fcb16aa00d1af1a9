"""The critic warm-up (consjump.training.critic_warmup) on the toy env: the actor and discriminator leave it exactly as
they entered, the critic learns unclipped, the learning rate is the one before, and the updates after it are PPO's."""

from __future__ import annotations

import copy
import os

import pytest
import torch
from fakes import FakeAMPEnv, fake_reference_sampler, one_torch_thread  # noqa: F401 (autouse fixture)

from consjump.training.amp import amp_runner_cfg
from consjump.training.checkpoints import AtomicOnPolicyRunner
from consjump.training.critic_warmup import add_critic_warmup
from consjump.training.ppo_cfg import ppo_runner_cfg
from consjump.training.runs import FRESH_CRITIC_LOAD, learn


def amp_runner(clip_param: float = 0.2) -> AtomicOnPolicyRunner:
    torch.manual_seed(0)
    cfg = amp_runner_cfg(algorithm={"clip_param": clip_param, "amp_cfg": {"replay_buffer_capacity": 2000}})
    runner = AtomicOnPolicyRunner(FakeAMPEnv(num_envs=8), cfg, log_dir=None, device="cpu")
    runner.alg.set_reference_sampler(fake_reference_sampler)
    return runner


def rollout(runner) -> torch.Tensor:
    """One rollout into the storage, as OnPolicyRunner.learn collects it; returns its critic observations."""
    with torch.inference_mode():
        obs = runner.env.get_observations()
        for _ in range(runner.cfg["num_steps_per_env"]):
            actions = runner.alg.act(obs)
            obs, rewards, dones, extras = runner.env.step(actions)
            runner.alg.process_env_step(obs, rewards, dones, extras)
        runner.alg.compute_returns(obs)
    return runner.alg.storage.observations.flatten(0, 1).clone()


def states(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return copy.deepcopy(module.state_dict())


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_warmup_holds_actor_discriminator_and_learning_rate_then_hands_over_to_ppo():
    runner = amp_runner()
    alg = runner.alg
    actor, critic, disc = states(alg.actor), states(alg.critic), states(alg.discriminator)
    lr = alg.learning_rate
    add_critic_warmup(alg, 2, learning_rate=3 * lr)
    for _ in range(2):
        rollout(runner)
        loss = alg.update()
        assert loss["critic_warmup"] == 1.0 and "amp_lsgan" not in loss and "amp_style_reward" in loss
        assert same(states(alg.actor), actor)  # parameters, action std and observation normaliser
        assert same(states(alg.discriminator), disc)
        assert alg.learning_rate == lr and all(g["lr"] == lr for g in alg.optimizer.param_groups)
        assert alg.schedule == "adaptive" and alg.use_clipped_value_loss
    assert not same(states(alg.critic), critic)
    assert all(p.requires_grad for p in alg.actor.parameters())
    # Adam kept moments for the critic only: the actor's first step after the warm-up is Adam's first step
    assert not any(alg.optimizer.state.get(p) for p in alg.actor.parameters())
    assert all(alg.optimizer.state.get(p) for p in alg.critic.parameters())
    rollout(runner)
    loss = alg.update()
    assert "critic_warmup" not in loss and "amp_lsgan" in loss
    assert not same(states(alg.actor), actor) and not same(states(alg.discriminator), disc)


def value_error_after_one_update(warm: bool, clip_param: float) -> tuple[float, float]:
    """Mean |V - return| over one rollout before and after one update (warm-up or PPO's), both read through the
    critic's normaliser of before the update: the update also refits the normaliser to the rollout, which on the toy
    env's small states rescales the inputs and would hide what the weights learnt."""
    runner = amp_runner(clip_param=clip_param)
    if warm:
        add_critic_warmup(runner.alg, 1, runner.alg.learning_rate)
    critic = runner.alg.critic
    obs = rollout(runner)
    returns = runner.alg.storage.returns.flatten(0, 1).squeeze(-1).clone()
    before = states(critic)
    with torch.no_grad():
        error_before = (critic(obs).squeeze(-1) - returns).abs().mean().item()
    runner.alg.update()
    critic.load_state_dict({k: before[k] if k.startswith("obs_normalizer") else v
                            for k, v in critic.state_dict().items()})
    with torch.no_grad():
        error_after = (critic(obs).squeeze(-1) - returns).abs().mean().item()
    return error_before, error_after


def test_warmup_fits_the_returns_beyond_the_clip_range_of_ppo():
    """PPO's clipped value loss gives a value no gradient once it is clip_param past its rollout estimate; with a
    small clip_param one PPO update barely closes the gap to the returns, while a warm-up update (unclipped) halves
    it."""
    start, ppo = value_error_after_one_update(False, clip_param=1e-3)
    same_start, warm = value_error_after_one_update(True, clip_param=1e-3)
    assert same_start == start
    assert warm < 0.5 * start
    assert start - warm > 3 * (start - ppo)


def test_plain_ppo_warmup_holds_the_actor():
    torch.manual_seed(0)
    runner = AtomicOnPolicyRunner(FakeAMPEnv(num_envs=8), ppo_runner_cfg(0.5), log_dir=None, device="cpu")
    actor = states(runner.alg.actor)
    add_critic_warmup(runner.alg, 1, 1e-3)
    rollout(runner)
    assert runner.alg.update()["critic_warmup"] == 1.0
    assert same(states(runner.alg.actor), actor)


def test_learn_runs_the_warmup_after_loading_and_refuses_it_without_a_checkpoint(tmp_path):
    first = amp_runner()
    first.save(str(tmp_path / "model_0.pt"))
    loaded_actor = states(first.alg.actor)
    runner = amp_runner()
    learn(runner, None, 2, str(tmp_path / "model_0.pt"), fresh_critic=True, critic_warmup=2)
    assert same(states(runner.alg.actor), loaded_actor)
    assert runner.current_learning_iteration == 2
    with pytest.raises(ValueError, match="--critic-warmup .* give --checkpoint"):
        learn(amp_runner(), None, 1, None, critic_warmup=1)
    with pytest.raises(ValueError, match="--critic-warmup must be >= 0"):
        add_critic_warmup(runner.alg, -1, 1e-3)


def test_a_fresh_critic_resume_keeps_the_actors_adam_state_and_learning_rate(tmp_path):
    trained = amp_runner()
    for _ in range(2):
        rollout(trained)
        trained.alg.update()
    assert trained.alg.learning_rate != 1e-3  # the adaptive schedule moved it
    trained.save(str(tmp_path / "model_1.pt"))
    saved = torch.load(tmp_path / "model_1.pt", weights_only=True)["optimizer_state_dict"]
    resumed = amp_runner()
    resumed.load(str(tmp_path / "model_1.pt"), FRESH_CRITIC_LOAD)
    alg = resumed.alg
    assert alg.learning_rate == trained.alg.learning_rate
    assert all(g["lr"] == trained.alg.learning_rate for g in alg.optimizer.param_groups)
    actor_params = list(alg.actor.parameters())
    for index, param in enumerate(actor_params):
        for key in ("exp_avg", "exp_avg_sq", "step"):
            assert torch.equal(alg.optimizer.state[param][key], saved["state"][index][key]), (index, key)
    assert not any(alg.optimizer.state.get(p) for p in alg.critic.parameters())
    assert not same(states(alg.critic), states(trained.alg.critic))
    # a checkpoint without the optimiser cannot give the actor's Adam state: said, with the file
    stripped = torch.load(tmp_path / "model_1.pt", weights_only=True)
    del stripped["optimizer_state_dict"]
    torch.save(stripped, tmp_path / "stripped.pt")
    with pytest.raises(ValueError, match="stripped.pt: no optimizer_state_dict"):
        amp_runner().load(str(tmp_path / "stripped.pt"), FRESH_CRITIC_LOAD)


def test_cli_refuses_a_warmup_without_a_checkpoint_before_it_makes_a_run_folder(tmp_path, capsys):
    from consjump.cli import main

    root = tmp_path / "logs"
    for task in (["low"], ["high", "--low", str(tmp_path / "unused.pt")]):
        assert main(["train", *task, "--num-envs", "2", "--max-iterations", "1", "--critic-warmup", "3",
                     "--log-root", str(root)]) == 2
        assert "--critic-warmup trains a critic for a checkpoint's actor" in capsys.readouterr().err
        assert not root.exists() or os.listdir(root) == []
