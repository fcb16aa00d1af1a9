"""LowUnderGateEnv on CPU (2 worlds, untrained policies): the frozen gate policy acts once per `decimation`
low-level steps and the learner observes and tracks the held command; the critic sees o_H; a gate episode's end is a
time-out for the low level; and `train low --under-gate` end to end (fresh critic, resume, bad input)."""

import glob
import json
import os

import numpy as np
import pytest
import torch
from fakes import one_torch_thread  # noqa: F401 (autouse fixture)
from test_gate_env import rsl_rl_actor, small_cfg

from consjump.cli import main
from consjump.envs.low_under_gate import LowUnderGateEnv
from consjump.kernels import gate_events as ge
from consjump.kernels import observations
from consjump.policy import untrained_low_level_policy


class SpyGatePolicy:
    """A gate policy whose k-th call returns fixed, distinct raw actions, some beyond the limits."""

    def __init__(self, num_envs):
        self.calls = 0
        self.num_envs = num_envs
        self.last = None

    def __call__(self, obs):
        assert obs.shape == (self.num_envs, ge.POLICY_DIM)
        k = self.calls
        self.calls += 1
        self.last = torch.tensor([[0.3 * k - 1.0, 0.4 - 0.3 * k], [1.5 - 0.2 * k, -0.5]])[: self.num_envs]
        return self.last.clone()


def held_command(cfg, raw):
    """SPEC's mapping in numpy: raw action + offset, clipped to the command ranges; (v_x, 0, w_z)."""
    a = cfg.actions
    v = np.clip(raw[:, 0] + a.offset[0], *a.v_x)
    w = np.clip(raw[:, 1] + a.offset[1], *a.w_z)
    return np.stack([v, np.zeros_like(v), w], 1)


def test_the_gate_policy_acts_every_decimation_steps_and_the_learner_sees_the_held_command():
    cfg = small_cfg()
    cfg.record_inner_trace = False
    spy = SpyGatePolicy(2)
    env = LowUnderGateEnv(cfg, spy, -1.0)
    learner = untrained_low_level_policy(seed=1)
    obs = env.get_observations()
    c = observations.COMMAND
    assert spy.calls == 1
    for t in range(12):
        expect = held_command(env.cfg, spy.last.numpy())
        np.testing.assert_allclose(obs["policy"][:, c:c + 3].numpy(), expect, atol=1e-6)
        np.testing.assert_allclose(obs["critic"][:, c:c + 3].numpy(), expect, atol=1e-6)
        np.testing.assert_allclose(env.low.commands_t.numpy(), expect, atol=1e-6)
        # the critic: the low level's 48 inputs, then o_H of the same state
        assert obs["critic"].shape == (2, observations.CRITIC_DIM + ge.POLICY_DIM)
        np.testing.assert_allclose(obs["critic"][:, observations.CRITIC_DIM:].numpy(),
                                   env.gate.obs["policy"].numpy())
        obs, reward, done, extras = env.step(0.3 * learner(obs["policy"]))
        assert spy.calls == 1 + (t + 1) // cfg.decimation
        assert reward.shape == done.shape == extras["time_outs"].shape == (2,)
        assert extras["amp_terminal"].shape == (2, obs["amp"].shape[-1])


def test_a_gate_episode_at_its_time_limit_ends_the_low_levels_as_a_failure():
    """A 0.3 s gate episode is 3 high-level steps: standing still (zero actions, zero commands), both worlds reach the
    time limit at the 15th low-level step and at no other, which terminates the low level's episode (no time-out);
    the log then has their gate statistics and reward sums."""
    cfg = small_cfg()
    cfg.record_inner_trace = False
    cfg.episode.episode_length_s = 0.3
    cfg.actions.offset = (0.0, 0.0)
    env = LowUnderGateEnv(cfg, lambda obs: torch.zeros(obs.shape[0], 2), -1.0)
    for t in range(20):
        _, _, done, extras = env.step(torch.zeros(2, 12))
        ends = t == 14
        np.testing.assert_array_equal(done.numpy(), [float(ends)] * 2)
        np.testing.assert_array_equal(extras["time_outs"].numpy(), [0.0, 0.0])
        if ends:
            log = extras["log"]
            np.testing.assert_array_equal(log["/gate/timeout"].numpy(), [1.0, 1.0])
            np.testing.assert_array_equal(log["/gate/contact_steps"].numpy(), [0.0, 0.0])
            assert log["/reward/track_lin_vel_xy"].shape == (2,)
        else:
            assert extras["log"] == {}


@pytest.mark.parametrize("success_weight", [0.0, 2.0])
def test_a_success_is_a_time_out_unless_a_success_reward_is_paid_in_its_step(success_weight):
    """Both worlds staged as passed with their run-out over: the gate episode ends in success at the end of the
    high-level step (the 5th low-level step). Without a success reward the low level's episode is cut as a time-out
    (rsl_rl bootstraps it); with one it terminates, so the reward is not counted again through V of that state."""
    cfg = small_cfg()
    cfg.record_inner_trace = False
    cfg.actions.offset = (0.0, 0.0)
    env = LowUnderGateEnv(cfg, lambda obs: torch.zeros(obs.shape[0], 2), 0.0, success_weight)
    env.gate.ep_t[:, ge.PASSED] = 1.0
    env.gate.ep_t[:, ge.CLEARED] = torch.tensor([1.0, 0.0])  # world 1 stayed in the frame: stuck, no success
    env.gate.ep_t[:, ge.SINCE_PASSAGE] = cfg.episode.post_passage_s
    for t in range(5):
        _, reward, done, extras = env.step(torch.zeros(2, 12))
        np.testing.assert_array_equal(done.numpy(), [float(t == 4)] * 2)
    np.testing.assert_array_equal(extras["log"]["/gate/success"].numpy(), [1.0, 0.0])
    np.testing.assert_array_equal(extras["time_outs"].numpy(), [float(success_weight == 0.0), 1.0])
    # the success reward on top of a standing step's terms, which both worlds earn alike
    assert float(reward[0] - reward[1]) == pytest.approx(success_weight, abs=0.3)


def test_plain_worlds_park_their_gate_and_keep_the_low_levels_own_command():
    """plain_share 0.5 of 2 worlds: world 0 runs the plain task. Its gate lies PARKED_GATE_SHIFT ahead with a SPEC
    size, and its command is the one its reset sampled (omnidirectional: v_y != 0), while world 1 holds the gate
    policy's. Standing (zero actions), nobody falls, so neither command changes."""
    cfg = small_cfg()
    cfg.record_inner_trace = False
    spy = SpyGatePolicy(2)
    env = LowUnderGateEnv(cfg, spy, -1.0, plain_share=0.5)
    gate = env.gate.gate_t.numpy()
    g = env.cfg.low.gate
    assert g.x[0] + ge.PARKED_GATE_SHIFT <= gate[0, 0] <= g.x[1] + ge.PARKED_GATE_SHIFT
    assert g.x[0] <= gate[1, 0] <= g.x[1]
    assert g.l_out[0] <= gate[0, 3] <= g.l_out[1]
    own = env.low.commands_t[0].clone().numpy()
    assert own[1] != 0.0 and abs(own[1]) <= cfg.low.commands.v_y[1]
    c = observations.COMMAND
    obs = env.get_observations()
    for t in range(12):
        np.testing.assert_allclose(env.low.commands_t[0].numpy(), own)
        np.testing.assert_allclose(obs["policy"][0, c:c + 3].numpy(), own)
        np.testing.assert_allclose(env.low.commands_t[1].numpy(), held_command(env.cfg, spy.last.numpy())[1],
                                   atol=1e-6)
        obs, _, done, _ = env.step(torch.zeros(2, 12))
        assert not done.any()


def test_a_plain_worlds_time_limit_is_a_time_out_and_stays_out_of_the_gate_log():
    """As the time-limit test above with world 0 plain: both episodes end at the 15th step, world 0's as a time-out
    (there was no gate to be late for), world 1's as a termination; the gate statistics come from world 1 alone, the
    reward sums from both."""
    cfg = small_cfg()
    cfg.record_inner_trace = False
    cfg.episode.episode_length_s = 0.3
    cfg.actions.offset = (0.0, 0.0)
    env = LowUnderGateEnv(cfg, lambda obs: torch.zeros(obs.shape[0], 2), -1.0, plain_share=0.5)
    for t in range(15):
        _, _, done, extras = env.step(torch.zeros(2, 12))
    np.testing.assert_array_equal(done.numpy(), [1.0, 1.0])
    np.testing.assert_array_equal(extras["time_outs"].numpy(), [1.0, 0.0])
    log = extras["log"]
    np.testing.assert_array_equal(log["/gate/timeout"].numpy(), [1.0])
    np.testing.assert_array_equal(log["/gate/contact_steps"].numpy(), [0.0])
    assert log["/reward/track_lin_vel_xy"].shape == (2,)
    # the parked gate is parked again in the next episode
    assert env.gate.gate_t[0, 0] >= ge.PARKED_GATE_SHIFT


def test_a_positive_gate_contact_weight_or_a_negative_success_weight_is_refused():
    with pytest.raises(ValueError, match="gate_contact_weight is a penalty"):
        LowUnderGateEnv(small_cfg(), SpyGatePolicy(2), 0.5)
    with pytest.raises(ValueError, match="gate_success_weight is a reward"):
        LowUnderGateEnv(small_cfg(), SpyGatePolicy(2), -1.0, -0.5)
    with pytest.raises(ValueError, match="plain_share must lie in"):
        LowUnderGateEnv(small_cfg(), SpyGatePolicy(2), -1.0, 0.0, 1.0)


def test_cli_train_low_under_gate_fine_tunes_a_plain_low_level(tmp_path, monkeypatch, capsys):
    root = str(tmp_path / "logs")
    quick = ["--num-envs", "2", "--log-root", root, "--runner-set", "num_steps_per_env=8", "--runner-set",
             "algorithm.num_mini_batches=1", "--runner-set", "algorithm.num_learning_epochs=1"]
    assert main(["train", "low", "--max-iterations", "1", "--run-name", "plain", *quick]) == 0
    (plain_run,) = glob.glob(os.path.join(root, "*_plain"))
    plain = os.path.join(plain_run, "model_0.pt")
    gate = tmp_path / "gate_policy.pt"
    torch.save({"actor_state_dict": rsl_rl_actor(ge.POLICY_DIM, ge.NUM_ACTIONS).state_dict(), "iter": 0}, gate)
    under = ["train", "low", "--under-gate", str(gate), "--max-iterations", "1", *quick]

    # the plain critic does not see the gate: refused, with the way out, and no run folder left behind
    assert main([*under, "--checkpoint", plain, "--run-name", "refused"]) == 2
    assert glob.glob(os.path.join(root, "*_refused")) == []

    assert main([*under, "--checkpoint", plain, "--fresh-critic", "--run-name", "tuned",
                 "--gate-contact-weight", "-2", "--gate-success-weight", "3"]) == 0
    (run,) = glob.glob(os.path.join(root, "*_tuned"))
    config = json.load(open(os.path.join(run, "config.json")))
    assert config["under_gate"]["gate_policy"] == str(gate) and config["under_gate"]["gate_contact_weight"] == -2.0
    assert config["under_gate"]["gate_success_weight"] == 3.0
    assert config["fresh_critic"] and config["env"]["sim"]["num_envs"] == 2
    assert config["under_gate"]["gate_env"]["decimation"] == 5
    before = torch.load(plain, weights_only=True)
    after = torch.load(os.path.join(run, "model_1.pt"), weights_only=True)
    assert after["critic_state_dict"]["mlp.0.weight"].shape[1] == observations.CRITIC_DIM + ge.POLICY_DIM
    # the actor and the discriminator went on from the plain checkpoint (one Adam step moves a weight ~1e-3)
    for part in ("actor_state_dict", "amp_discriminator_state_dict"):
        moved = max((after[part][k] - before[part][k]).abs().max() for k in before[part] if k.endswith("weight"))
        assert moved < 5e-3, (part, moved)

    # the fine-tuned checkpoint resumes under the gate without --fresh-critic, even where torch.load cannot keep the
    # saved device (a GPU run's file on a CPU: stood in for by refusing every load without map_location); a
    # one-iteration critic warm-up then leaves the actor (normaliser included) and the discriminator as they were
    real_load = torch.load

    def load_on_a_cpu_only_machine(*args, map_location=None, **kwargs):
        if map_location is None:
            raise RuntimeError("Attempting to deserialize object on a CUDA device")
        return real_load(*args, map_location=map_location, **kwargs)

    with monkeypatch.context() as patch:
        patch.setattr(torch, "load", load_on_a_cpu_only_machine)
        assert main([*under, "--checkpoint", os.path.join(run, "model_1.pt"), "--run-name", "again",
                     "--critic-warmup", "1"]) == 0
    (again,) = glob.glob(os.path.join(root, "*_again"))

    # back in the plain task the gate-seeing critic is refused the same way, and taken with --fresh-critic
    plain_task = ["train", "low", "--checkpoint", os.path.join(run, "model_1.pt"), "--max-iterations", "1", *quick]
    capsys.readouterr()
    assert main([*plain_task, "--run-name", "refused_plain"]) == 2
    assert "Without --under-gate the critic sees no gate" in capsys.readouterr().err
    assert glob.glob(os.path.join(root, "*_refused_plain")) == []
    assert main([*plain_task, "--fresh-critic", "--run-name", "plain_again"]) == 0
    warmed = torch.load(os.path.join(again, "model_2.pt"), weights_only=True)
    assert warmed["iter"] == 2 and json.load(open(os.path.join(again, "config.json")))["critic_warmup"] == 1
    for part in ("actor_state_dict", "amp_discriminator_state_dict"):
        assert all(torch.equal(warmed[part][k], after[part][k]) for k in after[part]), part
    assert not torch.equal(warmed["critic_state_dict"]["mlp.0.weight"], after["critic_state_dict"]["mlp.0.weight"])


def test_cli_train_low_under_a_missing_gate_policy(tmp_path, capsys):
    assert main(["train", "low", "--under-gate", str(tmp_path / "nope.pt"), "--log-root", str(tmp_path)]) == 2
    assert "nope.pt" in capsys.readouterr().err


def test_cli_plain_share_without_a_gate_policy_is_refused(tmp_path, capsys):
    assert main(["train", "low", "--plain-share", "0.25", "--log-root", str(tmp_path)]) == 2
    assert "--plain-share 0.25 needs --under-gate" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []
