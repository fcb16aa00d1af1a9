"""AMPPPO through rsl_rl's own OnPolicyRunner: a short run, checkpoint contents, exact resume, checked loading."""

from __future__ import annotations

import os

import pytest
import torch
from fakes import FakeAMPEnv, fake_reference_sampler, one_torch_thread  # noqa: F401 (autouse fixture)

from consjump.training.amp import AMPPPO, amp_runner_cfg
from consjump.training.checkpoints import AtomicOnPolicyRunner, load_checkpoint, save_checkpoint_atomic
from rsl_rl.runners import OnPolicyRunner

AMP_KEYS = ("amp_discriminator_state_dict", "amp_optimizer_state_dict", "amp_replay_buffer")


def small_cfg() -> dict:
    return amp_runner_cfg(algorithm={"amp_cfg": {"replay_buffer_capacity": 2000}})


def make_runner(env: FakeAMPEnv, log_dir: str | None, runner_class=AtomicOnPolicyRunner):
    runner = runner_class(env, small_cfg(), log_dir=log_dir, device="cpu")
    runner.alg.set_reference_sampler(fake_reference_sampler)
    return runner


def assert_same(a, b, where: str = "") -> None:
    """Recursive equality of checkpoint contents (tensors exactly equal)."""
    assert type(a) is type(b), where
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    else:
        assert a == b, where


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """Two iterations on 8 fake envs; returns (runner, checkpoint path)."""
    torch.manual_seed(0)
    log_dir = tmp_path_factory.mktemp("run")
    runner = make_runner(FakeAMPEnv(num_envs=8), str(log_dir))
    runner.learn(num_learning_iterations=2)
    return runner, log_dir / "model_1.pt"


def test_run_writes_weights_only_checkpoint_with_amp_state(trained):
    runner, ckpt_path = trained
    assert isinstance(runner.alg, AMPPPO)
    assert ckpt_path.is_file()
    assert not [p for p in os.listdir(ckpt_path.parent) if p.endswith(".tmp")]
    ckpt = torch.load(ckpt_path, weights_only=True)
    assert ckpt["iter"] == 1
    for key in AMP_KEYS:
        assert key in ckpt
    # 2 iterations x 24 steps x 8 envs policy pairs, all kept (capacity 2000).
    assert ckpt["amp_replay_buffer"]["size"] == 2 * 24 * 8
    assert ckpt["amp_discriminator_state_dict"]["normalizer.count"] > 0


def test_loss_dict_reports_amp_diagnostics(trained):
    runner, _ = trained
    runner.alg.storage.clear()
    with torch.inference_mode():
        obs = runner.env.get_observations()
        for _ in range(runner.cfg["num_steps_per_env"]):
            runner.alg.act(obs)
            obs, rewards, dones, extras = runner.env.step(runner.alg.transition.actions)
            runner.alg.process_env_step(obs, rewards, dones, extras)
        runner.alg.compute_returns(obs)
    loss = runner.alg.update()
    for key in ("amp_lsgan", "amp_grad_penalty", "amp_d_policy", "amp_d_reference", "amp_style_reward"):
        assert key in loss and isinstance(loss[key], float)
    assert 0.0 <= loss["amp_style_reward"] <= 1.0


def test_resume_restores_identical_state(trained, tmp_path):
    _, ckpt_path = trained
    saved = torch.load(ckpt_path, weights_only=True)
    resumed = make_runner(FakeAMPEnv(num_envs=8, seed=1), None)
    resumed.load(str(ckpt_path))
    assert resumed.current_learning_iteration == 1
    assert resumed.alg.learning_rate == saved["optimizer_state_dict"]["param_groups"][0]["lr"]
    again = resumed.alg.save()
    again["iter"], again["infos"] = resumed.current_learning_iteration, None
    assert_same(again, saved)  # actor/critic (+ normalisers), both optimizers, discriminator (+ normaliser), buffer
    # Training goes on from the restored state, through the plain rsl_rl runner API.
    resumed.learn(num_learning_iterations=1)
    assert len(resumed.alg.replay_buffer) == 3 * 24 * 8


def test_plain_on_policy_runner_runs_and_loads(trained):
    _, ckpt_path = trained
    runner = make_runner(FakeAMPEnv(num_envs=8), None, runner_class=OnPolicyRunner)
    runner.load(str(ckpt_path))
    runner.learn(num_learning_iterations=1)
    assert runner.current_learning_iteration == 1


def test_mismatched_observation_size_fails_clearly(trained):
    _, ckpt_path = trained
    runner = make_runner(FakeAMPEnv(num_envs=8, policy_dim=46), None)
    with pytest.raises(ValueError, match=r"model_1\.pt: 'actor' observation size mismatch: checkpoint has 45"):
        runner.load(str(ckpt_path))
    amp_mismatch = r"model_1\.pt: 'amp' observation size mismatch: checkpoint has 43, the env gives 40"
    with pytest.raises(ValueError, match=amp_mismatch):
        load_checkpoint(ckpt_path, {"critic": 48, "amp": 40})
    with pytest.raises(ValueError, match="Unknown observation fields"):
        load_checkpoint(ckpt_path, {"policy": 45})
    # A load_cfg that skips the actor skips its size check too.
    runner.load(str(ckpt_path), load_cfg={"critic": True})


def test_non_weights_only_checkpoint_is_rejected(tmp_path):
    path = tmp_path / "pickled.pt"
    torch.save({"actor_state_dict": {}, "obj": object()}, path)
    with pytest.raises(ValueError, match="pickled.pt: not loadable with weights_only=True"):
        load_checkpoint(path, {})


def test_atomic_save_keeps_old_file_on_failure(tmp_path):
    path = tmp_path / "model_0.pt"
    save_checkpoint_atomic({"x": torch.ones(2)}, path)
    with pytest.raises(Exception):
        save_checkpoint_atomic({"x": lambda: None}, path)  # unpicklable: torch.save fails mid-write
    assert torch.equal(torch.load(path, weights_only=True)["x"], torch.ones(2))
    assert os.listdir(tmp_path) == ["model_0.pt"]
