"""AMP maths and AMPPPO's per-step logic against hand-computed values (CPU, no simulator)."""

from __future__ import annotations

import pytest
import torch
from fakes import AMP_DIM, FakeAMPEnv, fake_reference_sampler, one_torch_thread  # noqa: F401 (autouse fixture)

from consjump.training.amp import (
    AMPPPO,
    Discriminator,
    ReplayBuffer,
    amp_runner_cfg,
    compose_reward,
    gradient_penalty,
    lsgan_loss,
    style_reward_from_scores,
)


def make_alg(env: FakeAMPEnv, **amp_overrides) -> AMPPPO:
    """AMPPPO built the way OnPolicyRunner builds it, without the runner."""
    amp_cfg = {"replay_buffer_capacity": 1000, **amp_overrides}
    cfg = amp_runner_cfg(algorithm={"amp_cfg": amp_cfg})
    cfg["multi_gpu"] = None
    return AMPPPO.construct_algorithm(env.get_observations(), env, cfg, "cpu")


def test_lsgan_loss_hand_computed():
    d_ref = torch.tensor([1.0, 0.0])  # (0^2 + 1^2) / 2 = 0.5
    d_pol = torch.tensor([-1.0, 1.0])  # (0^2 + 2^2) / 2 = 2.0
    assert lsgan_loss(d_ref, d_pol).item() == pytest.approx(0.5 * (0.5 + 2.0))


def test_gradient_penalty_hand_computed():
    w = torch.tensor([3.0, -4.0])
    x = torch.randn(5, 2, requires_grad=True)
    # Linear D: dD/dx = w everywhere, ||w||^2 = 25.
    assert gradient_penalty((x * w).sum(-1), x, 10.0).item() == pytest.approx(250.0)
    # Quadratic D = |x|^2: dD/dx = 2x; rows [1, 2] and [0, 1] give 20 and 4, mean 12.
    x = torch.tensor([[1.0, 2.0], [0.0, 1.0]], requires_grad=True)
    assert gradient_penalty(x.square().sum(-1), x, 10.0).item() == pytest.approx(120.0)


def test_gradient_penalty_is_differentiable_in_weights():
    disc = Discriminator(3, hidden_dims=[8])
    x = torch.randn(4, 6, requires_grad=True)
    gradient_penalty(disc(x), x, 10.0).backward()
    assert disc.mlp[0].weight.grad is not None and disc.mlp[0].weight.grad.abs().sum() > 0


def test_style_reward_hand_computed():
    d = torch.tensor([1.0, 0.0, -1.0, 3.0, -3.0, 2.0])
    expected = torch.tensor([1.0, 0.75, 0.0, 0.0, 0.0, 0.75])
    torch.testing.assert_close(style_reward_from_scores(d), expected)
    torch.testing.assert_close(style_reward_from_scores(d, scale=2.0), 2.0 * expected)


def test_compose_reward_toy():
    env_r = torch.tensor([1.0, -2.0, 0.5])
    style = torch.tensor([0.0, 1.0, 0.5])
    torch.testing.assert_close(compose_reward(env_r, style, 1.0, 0.2), torch.tensor([1.0, -1.8, 0.6]))
    torch.testing.assert_close(compose_reward(env_r, style, 0.8, 0.2), torch.tensor([0.8, -1.4, 0.5]))


def test_replay_buffer_wraps_and_round_trips():
    buf = ReplayBuffer(2, capacity=4)
    buf.insert(torch.arange(6.0).view(3, 2), -torch.arange(6.0).view(3, 2))
    buf.insert(torch.full((3, 2), 9.0), torch.full((3, 2), -9.0))  # rows 3, 0, 1 overwritten
    assert len(buf) == 4 and buf.insert_pos == 2
    torch.testing.assert_close(buf.states, torch.tensor([[9.0, 9], [9, 9], [4, 5], [9, 9]]))
    other = ReplayBuffer(2, capacity=4)
    other.load_state_dict(buf.state_dict())
    torch.testing.assert_close(other.states, buf.states)
    torch.testing.assert_close(other.next_states, buf.next_states)
    assert (other.insert_pos, other.size) == (buf.insert_pos, buf.size)
    with pytest.raises(ValueError, match="capacity 4"):
        ReplayBuffer(2, capacity=8).load_state_dict(buf.state_dict())
    with pytest.raises(RuntimeError, match="empty"):
        ReplayBuffer(2, capacity=4).sample(1)


def test_discriminator_separates_toy_distributions():
    torch.manual_seed(0)
    alg = make_alg(FakeAMPEnv(), learning_rate=1e-3)
    policy_s = -1.0 + 0.2 * torch.randn(1000, AMP_DIM)
    alg.replay_buffer.insert(policy_s, policy_s + 0.01 * torch.randn(1000, AMP_DIM))
    alg.set_reference_sampler(fake_reference_sampler)
    first = alg.update_discriminator(num_steps=1, batch_size=256)
    last = alg.update_discriminator(num_steps=25, batch_size=128)
    assert last["amp_lsgan"] < first["amp_lsgan"]
    with torch.no_grad():
        d_ref = alg.discriminator.score(*fake_reference_sampler(500)).mean().item()
        d_pol = alg.discriminator.score(*alg.replay_buffer.sample(500)).mean().item()
        r_ref = alg.discriminator.style_reward(*fake_reference_sampler(500)).mean().item()
        r_pol = alg.discriminator.style_reward(*alg.replay_buffer.sample(500)).mean().item()
    assert d_ref > 0.5 and d_pol < -0.5, (d_ref, d_pol)
    assert r_ref > 0.8 and r_pol < 0.2, (r_ref, r_pol)
    # The normaliser saw both distributions: mean ~0 between the two modes at +-1.
    assert alg.discriminator.normalizer.mean.abs().max() < 0.2


def test_process_env_step_pairs_terminal_states_and_blends_reward():
    torch.manual_seed(0)
    env = FakeAMPEnv(num_envs=8, max_episode_length=20)
    alg = make_alg(env, env_reward_coef=1.0, style_reward_coef=0.2)
    obs = env.get_observations()
    env.episode_length_buf[:3] = env.max_episode_length - 1  # envs 0-2 time out in this step
    env.state[3, 0] = 10.0  # env 3 terminates
    with torch.inference_mode():
        alg.act(obs)
        values = alg.transition.values.clone()
        s_prev = obs["amp"].clone()
        next_obs, rewards, dones, extras = env.step(alg.transition.actions)
        alg.process_env_step(next_obs, rewards, dones, extras)
    done = dones.bool()
    assert done[:4].all() and not done[4:].any()
    expected_next = torch.where(done.view(-1, 1), extras["amp_terminal"], next_obs["amp"])
    assert not torch.equal(expected_next[:4], next_obs["amp"][:4])  # terminal rows really differ from reset ones
    torch.testing.assert_close(alg.replay_buffer.states[:8], s_prev)
    torch.testing.assert_close(alg.replay_buffer.next_states[:8], expected_next)
    style = alg.discriminator.style_reward(s_prev, expected_next)
    expected = 1.0 * rewards + 0.2 * style + alg.gamma * values.squeeze(1) * extras["time_outs"].float()
    torch.testing.assert_close(alg.storage.rewards[0].squeeze(1), expected)


def test_contract_errors_are_clear():
    env = FakeAMPEnv()
    alg = make_alg(env)
    obs = env.get_observations()
    with torch.inference_mode():
        alg.act(obs)
        next_obs, rewards, dones, extras = env.step(alg.transition.actions)
        with pytest.raises(KeyError, match="amp_terminal"):
            alg.process_env_step(next_obs, rewards, dones, {"time_outs": extras["time_outs"]})
        with pytest.raises(ValueError, match="shape"):
            alg.process_env_step(next_obs, rewards, dones, {**extras, "amp_terminal": extras["amp_terminal"][:, :5]})
        with pytest.raises(ValueError, match="in place"):
            alg.process_env_step(obs, rewards, dones, extras)
    with pytest.raises(RuntimeError, match="set_reference_sampler"):
        alg.update_discriminator(1, 4)
    alg.set_reference_sampler(lambda n: (torch.zeros(n, 40), torch.zeros(n, 40)))
    alg.replay_buffer.insert(torch.zeros(4, AMP_DIM), torch.zeros(4, AMP_DIM))
    with pytest.raises(ValueError, match=r"expected \(4, 43\)"):
        alg.update_discriminator(1, 4)


def test_missing_amp_group_is_rejected():
    env = FakeAMPEnv()
    obs = env.get_observations()
    del obs["amp"]
    env.get_observations = lambda: obs
    with pytest.raises(ValueError, match="observation group 'amp'"):
        make_alg(env)
