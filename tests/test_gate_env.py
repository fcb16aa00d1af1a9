"""GateEnv over the simulator on CPU (2 worlds, untrained low level): the 5:1 stepping with the held command, o_H
from the simulated state, resets with given gates, policy loading, a 2-iteration training run with resume, the
CLI pieces, and bad input."""

import argparse
import json
import os
import shutil
import warnings

import numpy as np
import pytest
import torch
from fakes import one_torch_thread  # noqa: F401 (autouse fixture)
from reference import rotate_inv
from tensordict import TensorDict

from consjump import gate_cli
from consjump.envs.gate_env import GateEnv, GateEnvConfig, load_high_level_policy
from consjump.kernels import gate_events as ge
from consjump.policy import load_low_level_policy, untrained_low_level_policy
from consjump.scenes import aliengo
from consjump.training.high_level import check_critic_scale, high_runner_cfg, train_high
from consjump.training.symmetry import mirror_gate_batch, symmetry_cfg
from rsl_rl.models import MLPModel

GATES = torch.tensor([[2.0, 0.3, 0.55, 0.9, 0.7, 0.05], [4.0, -1.0, 0.6, 0.8, 0.6, 0.03]])


class SpyPolicy:
    """The untrained low-level actor, recording every observation it is called with."""

    def __init__(self):
        self.actor = untrained_low_level_policy(seed=1)
        self.calls: list[torch.Tensor] = []

    def __call__(self, obs):
        self.calls.append(obs.clone())
        return 0.3 * self.actor(obs)


def small_cfg(num_envs=2) -> GateEnvConfig:
    cfg = GateEnvConfig()
    cfg.low.sim.num_envs = num_envs
    cfg.record_inner_trace = True
    return cfg


def rsl_rl_actor(obs_dim: int, num_actions: int, seed: int = 0) -> MLPModel:
    torch.manual_seed(seed)
    obs = TensorDict({"policy": torch.zeros(2, obs_dim)}, batch_size=[2])
    model = MLPModel(obs, {"actor": ["policy"]}, "actor", num_actions, [512, 256, 128], "elu", True,
                     {"class_name": "GaussianDistribution", "init_std": 1.0, "std_type": "scalar"})
    with torch.no_grad():  # non-trivial normaliser statistics, so loading them is tested
        model.obs_normalizer._mean.uniform_(-1, 1)
        model.obs_normalizer._std.uniform_(0.5, 2.0)
    return model


@pytest.fixture(scope="module")
def low_ckpt(tmp_path_factory):
    path = tmp_path_factory.mktemp("low") / "model_0.pt"
    torch.save({"actor_state_dict": rsl_rl_actor(45, 12).state_dict(), "iter": 0}, path)
    return path


@pytest.fixture(scope="module")
def spy_env():
    spy = SpyPolicy()
    env = GateEnv(small_cfg(), spy)
    return env, spy


def test_low_level_called_five_times_per_step_with_the_held_command(spy_env):
    env, spy = spy_env
    env.reset_with_gates(GATES)
    actions = torch.tensor([[[1.0, 0.5], [3.0, -2.0]], [[-0.5, 0.2], [0.4, 1.0]]])
    for a in actions:
        spy.calls.clear()
        env.step(a)
        assert len(spy.calls) == 5
        cmd = a + torch.tensor(env.cfg.actions.offset)  # command = policy output + offset
        held = torch.stack([cmd[:, 0].clamp(0.0, 2.4), torch.zeros(2), cmd[:, 1].clamp(-1.57, 1.57)], 1)
        for obs in spy.calls:
            assert obs.shape == (2, 45)
            torch.testing.assert_close(obs[:, 42:45], held)
        torch.testing.assert_close(env.low.commands_t, held)
        assert env.inner_trace["base_pos"].shape == (5, 2, 3)


def test_action_limit_penalty_uses_the_unclipped_command(spy_env):
    env, _ = spy_env
    env.reset_with_gates(GATES)
    env.step(torch.tensor([[3.0, 0.0], [1.0, -2.0]]) - torch.tensor(env.cfg.actions.offset))
    limits = env.terms_t[:, ge.REWARD_NAMES.index("action_limits")]
    torch.testing.assert_close(limits, torch.tensor([-8.0 * 0.6, -8.0 * 0.43]), rtol=1e-4, atol=1e-4)


def test_observation_from_the_simulated_state(spy_env):
    env, _ = spy_env
    obs = env.reset_with_gates(GATES)
    torch.testing.assert_close(env.gate_t, GATES)
    np.testing.assert_allclose(obs["policy"][:, 31:34].numpy(), [[1, 0, 0]] * 2, atol=0.5)  # gate ahead
    a = torch.tensor([[1.2, 0.3], [0.8, -0.4]])
    obs, rew, done, extras = env.step(a)
    q = env.sim.state_0.joint_q.numpy().reshape(2, 19)
    qd = env.sim.state_0.joint_qd.numpy().reshape(2, 18)
    g = GATES.numpy()
    rel = g[:, :3] - q[:, :3]
    d = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    ref = np.concatenate([rotate_inv(q[:, 3:7], qd[:, 3:6]), rotate_inv(q[:, 3:7], np.tile([0, 0, -1.0], (2, 1))),
                          q[:, 7:] - aliengo.NOMINAL_Q, qd[:, 6:]], 1)
    o = obs["policy"].numpy()
    np.testing.assert_allclose(o[:, :30], ref, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(o[:, 31:34], d, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(o[:, 34:36], a.numpy())
    np.testing.assert_allclose(o[:, 36:38], g[:, 3:5])
    np.testing.assert_allclose(obs["critic"][:, 38:].numpy(), qd[:, :3], rtol=1e-5, atol=1e-5)
    assert extras["time_outs"].shape == (2,) and extras["stats"].shape == (2, len(env.stat_names))


def test_episode_ends_at_the_time_limit_with_time_outs_and_stats(spy_env):
    env, spy = spy_env
    env.low_policy = lambda obs: torch.zeros(obs.shape[0], 12)  # stands under PD: only the time limit ends it
    try:
        env.reset_with_gates(GATES)
        dones = 0
        for _ in range(env.max_episode_length):
            obs, rew, done, extras = env.step(torch.zeros(2, 2))
            dones += int(done.sum())
            assert torch.isfinite(rew).all() and torch.isfinite(obs["policy"]).all()
    finally:
        env.low_policy = spy
    assert done.all() and dones == 2
    stats = {name: extras["stats"][:, i] for i, name in enumerate(env.stat_names)}
    assert (stats["passed"] == 0).all() and (stats["fell"] == 0).all() and (stats["timeout"] == 1).all()
    torch.testing.assert_close(stats["time"], torch.full((2,), env.cfg.episode.episode_length_s), atol=1e-3, rtol=0)
    torch.testing.assert_close(extras["time_outs"], stats["timeout"])
    assert set(extras["log"]) >= {"/gate/success", "/gate/collisions", "/reward/centre_tracking"}
    assert (env.episode_length_buf == 0).all()
    assert not torch.equal(env.gate_t, GATES)  # new random gates after the reset


def test_moving_gate_shifts_once_when_the_robot_is_near(spy_env):
    env, _ = spy_env
    env.reset_with_gates(GATES)
    env.set_gate_shift(torch.tensor([10.0, 0.0]), torch.tensor([0.5, 0.5]))
    env.step(torch.zeros(2, 2))
    torch.testing.assert_close(env.gate_t[:, 1], torch.tensor([0.8, -1.0]))
    env.step(torch.zeros(2, 2))
    torch.testing.assert_close(env.gate_t[:, 1], torch.tensor([0.8, -1.0]))


def test_reset_with_gates_rejects_bad_gates(spy_env):
    env, _ = spy_env
    with pytest.raises(ValueError, match="shape"):
        env.reset_with_gates(GATES[:1])
    bad = GATES.clone()
    bad[0, 4] = 1.0
    with pytest.raises(ValueError, match="l_in < l_out"):
        env.reset_with_gates(bad)
    with pytest.raises(ValueError, match="gate 0 has l_out 0.9, l_in 1, thickness 0.05"):
        env.reset_with_gates(bad)


# -- loading ------------------------------------------------------------------------------------------------------
def test_rsl_rl_checkpoint_loads_as_the_deterministic_actor(low_ckpt):
    model = rsl_rl_actor(45, 12)
    policy = load_low_level_policy(low_ckpt)
    x = torch.randn(5, 45)
    with torch.no_grad():
        torch.testing.assert_close(policy(x), model(TensorDict({"policy": x}, batch_size=[5])))


def test_torchscript_export_loads(tmp_path):
    model = rsl_rl_actor(45, 12, seed=3)
    path = tmp_path / "policy.pt"
    torch.jit.script(model.as_jit()).save(str(path))
    policy = load_low_level_policy(path)
    x = torch.randn(3, 45)
    with torch.no_grad():
        torch.testing.assert_close(policy(x), model(TensorDict({"policy": x}, batch_size=[3])))
    with pytest.raises(ValueError, match="does not accept a \\(38,\\) observation"):
        load_high_level_policy(path)


def test_missing_low_level_checkpoint(tmp_path):
    with pytest.raises(FileNotFoundError, match="low-level checkpoint not found: .*nope.pt"):
        load_low_level_policy(tmp_path / "nope.pt")


def test_low_level_observation_size_mismatch(tmp_path):
    path = tmp_path / "wrong.pt"
    torch.save({"actor_state_dict": rsl_rl_actor(48, 12).state_dict()}, path)
    with pytest.raises(ValueError, match="wrong.pt: 'actor' observation size mismatch: checkpoint has 48, "
                                         "the env gives 45"):
        load_low_level_policy(path)


def test_wrong_number_of_actions(tmp_path):
    path = tmp_path / "two.pt"
    torch.save({"actor_state_dict": rsl_rl_actor(45, 2).state_dict()}, path)
    with pytest.raises(ValueError, match="two.pt: the actor outputs 2 values, expected 12"):
        load_low_level_policy(path)


def test_bad_config_fails_before_building():
    cfg = small_cfg()
    cfg.decimation = 0
    with pytest.raises(ValueError, match="decimation must be positive"):
        GateEnv(cfg, untrained_low_level_policy())
    cfg = small_cfg()
    cfg.rewards.weights["speed"] = 1.0
    with pytest.raises(ValueError, match="unknown terms \\['speed'\\]"):
        GateEnv(cfg, untrained_low_level_policy())
    cfg = small_cfg()
    cfg.rewards.scale = 0.0
    with pytest.raises(ValueError, match="rewards.scale must be positive, got 0.0"):
        GateEnv(cfg, untrained_low_level_policy())


# -- training and CLI ---------------------------------------------------------------------------------------------
def tiny_runner_cfg() -> dict:
    cfg = high_runner_cfg()
    cfg["num_steps_per_env"] = 4
    cfg["algorithm"]["num_mini_batches"] = 1
    cfg["algorithm"]["num_learning_epochs"] = 1
    return cfg


def _parser():
    p = argparse.ArgumentParser()
    gate_cli.add_parsers(p.add_subparsers(dest="command"))
    return p


def test_two_iteration_training_writes_and_resumes(low_ckpt, tmp_path):
    cfg = small_cfg()
    cfg.record_inner_trace = False
    run = train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 2, log_root=str(tmp_path), run_name="t")
    assert os.path.basename(run).endswith("_t")
    ckpt = torch.load(os.path.join(run, "model_1.pt"), weights_only=True)
    assert ckpt["iter"] == 1 and ckpt["actor_state_dict"]["mlp.0.weight"].shape == (512, ge.POLICY_DIM)
    assert ckpt["critic_state_dict"]["mlp.0.weight"].shape == (512, ge.CRITIC_DIM)
    config = json.load(open(os.path.join(run, "config.json")))
    assert config["env"]["low"]["gate"]["enabled"] and config["env"]["decimation"] == 5
    assert any(f.startswith("events.out.tfevents") for f in os.listdir(run))
    policy = load_high_level_policy(os.path.join(run, "model_1.pt"))
    assert policy(torch.zeros(3, ge.POLICY_DIM)).shape == (3, 2)
    # resume through the CLI: the newest run under the log root, one more iteration
    args = _parser().parse_args(["train-high", "--low", str(low_ckpt), "--num-envs", "2", "--max-iterations", "1",
                                 "--resume", "--log-root", str(tmp_path), "--run-name", "r",
                                 "--runner-set", "num_steps_per_env=4", "--runner-set", "algorithm.num_mini_batches=1",
                                 "--reset-action-std", "0.3", "0.2", "--symmetry", "mirror-loss",
                                 "--mirror-loss-coeff", "0.5", "--freeze-actor-normalizer"])
    assert args.func(args) == 0
    resumed = [d for d in os.listdir(tmp_path) if d.endswith("_r")]
    assert len(resumed) == 1
    ckpt2 = torch.load(tmp_path / resumed[0] / "model_2.pt", weights_only=True)
    assert ckpt2["iter"] == 2
    resumed_cfg = json.load(open(tmp_path / resumed[0] / "config.json"))
    assert resumed_cfg["resumed_from"].endswith("model_1.pt") and resumed_cfg["reset_action_std"] == [0.3, 0.2]
    assert resumed_cfg["frozen_actor_normalizer"] is True
    # the actor's input scaling is model_1's, bit for bit; the critic's learnt on from the resumed iteration
    for key in ("_mean", "_var", "count"):
        name = f"obs_normalizer.{key}"
        assert torch.equal(ckpt2["actor_state_dict"][name], ckpt["actor_state_dict"][name]), name
    assert ckpt2["critic_state_dict"]["obs_normalizer.count"] > ckpt["critic_state_dict"]["obs_normalizer.count"]
    assert resumed_cfg["runner"]["algorithm"]["symmetry_cfg"] == symmetry_cfg("mirror-loss", 0.5)
    # the noise was reset before the one PPO iteration, which moves it by at most a few learning-rate steps
    std = ckpt2["actor_state_dict"]["distribution.std_param"]
    assert torch.allclose(std, torch.tensor([0.3, 0.2]), atol=0.03), std


def test_fresh_critic_resume_keeps_the_actor_and_starts_the_critic_anew(low_ckpt, tmp_path):
    cfg = small_cfg()
    cfg.record_inner_trace = False
    run = train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path), run_name="a")
    before = torch.load(os.path.join(run, "model_0.pt"), weights_only=True)
    # a critic far from any fresh initialisation (which, with the same seed, would repeat run a's)
    before["critic_state_dict"]["mlp.0.weight"] += 1.0
    torch.save(before, tmp_path / "shifted.pt")
    for fresh in (False, True):
        run2 = train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path), run_name=f"b{fresh}",
                          resume_from=str(tmp_path / "shifted.pt"), fresh_critic=fresh)
        after = torch.load(os.path.join(run2, "model_1.pt"), weights_only=True)
        assert json.load(open(os.path.join(run2, "config.json")))["fresh_critic"] == fresh
        # one Adam step (1 epoch, 1 mini-batch) moves a loaded weight by about the learning rate, 1e-3
        actor_moved = (after["actor_state_dict"]["mlp.0.weight"] - before["actor_state_dict"]["mlp.0.weight"]).abs()
        critic_moved = (after["critic_state_dict"]["mlp.0.weight"]
                        - before["critic_state_dict"]["mlp.0.weight"]).abs()
        assert actor_moved.max() < 3e-3
        assert (critic_moved.min() > 0.5) == fresh and (critic_moved.max() < 3e-3) != fresh, critic_moved
    with pytest.raises(ValueError, match="--fresh-critic keeps the actor of a checkpoint"):
        train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path), fresh_critic=True)


def test_resuming_a_critic_trained_under_another_reward_scale_is_refused(low_ckpt, tmp_path):
    ckpt = tmp_path / "model_5.pt"
    ckpt.write_bytes(b"")
    check_critic_scale(str(ckpt), 0.01)  # no config beside it: nothing to check
    # a shipped policy's config from before rewards.scale existed: its critic learnt unscaled returns
    (tmp_path / "training_config.json").write_text(json.dumps({"env": {"rewards": {"weights": {"passage": 1.0}}}}))
    with pytest.raises(ValueError, match=r"model_5\.pt: its critic was trained at rewards\.scale=1\.0 .*fresh-critic"):
        check_critic_scale(str(ckpt), 0.01)
    check_critic_scale(str(ckpt), 1.0)
    # a run folder's config.json is the one read
    (tmp_path / "config.json").write_text(json.dumps({"env": {"rewards": {"scale": 0.01}}}))
    check_critic_scale(str(ckpt), 0.01)
    cfg = small_cfg()
    cfg.rewards.scale = 1.0
    with pytest.raises(ValueError, match=r"trained at rewards\.scale=0\.01 .*this run uses 1\.0"):
        train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path / "runs"), resume_from=str(ckpt))
    assert not (tmp_path / "runs").exists()  # refused before any run folder is written


def test_mirror_loss_training_makes_the_actor_act_alike_on_both_sides(low_ckpt, spy_env, tmp_path):
    """The same short run with and without --symmetry mirror-loss: the mirror loss leaves the actor's commands on
    mirrored observations much closer to the mirrored commands."""
    env, _ = spy_env
    both, _ = mirror_gate_batch(env, env.reset_with_gates(GATES), None)
    error = {}
    for mode, coeff in (("off", None), ("mirror-loss", 100.0)):
        runner = tiny_runner_cfg()
        runner["algorithm"].update(num_learning_epochs=5, schedule="fixed")
        runner["algorithm"]["symmetry_cfg"] = symmetry_cfg(mode, coeff)
        run = train_high(str(low_ckpt), small_cfg(), runner, 3, log_root=str(tmp_path), run_name=mode)
        assert json.load(open(os.path.join(run, "config.json")))["runner"]["algorithm"]["symmetry_cfg"] == \
            symmetry_cfg(mode, coeff)
        with torch.no_grad():
            a = load_high_level_policy(os.path.join(run, "model_2.pt"))(both["policy"])
        _, mirrored = mirror_gate_batch(env, None, a[:2])
        error[mode] = float(((a[2:] - mirrored[2:]) ** 2).mean())
    assert error["mirror-loss"] < 0.1 * error["off"], error


def test_eval_env_takes_the_command_mapping_the_policy_was_trained_with(low_ckpt, tmp_path):
    from consjump.envs.gate_env import gate_env_config

    cfg = small_cfg()
    cfg.record_inner_trace = False
    cfg.actions.offset, cfg.actions.v_x, cfg.decimation = (1.0, 0.1), (0.2, 2.0), 4
    run = train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path), run_name="m")
    restored = gate_env_config(3, "cpu", 7, os.path.join(run, "model_0.pt"))
    assert (restored.actions.offset, restored.actions.v_x, restored.actions.w_z) == ((1.0, 0.1), (0.2, 2.0),
                                                                                    (-1.57, 1.57))
    assert restored.decimation == 4 and restored.low.sim.num_envs == 3 and not restored.gate_distance_obs
    assert gate_env_config(3, "cpu", 7).actions.offset == (1.2, 0.0)  # no policy: the defaults
    # copied away from its run folder, it gets the defaults, and a warning that names the file
    alone = tmp_path / "alone" / "model_0.pt"
    alone.parent.mkdir()
    shutil.copy(os.path.join(run, "model_0.pt"), alone)
    with pytest.warns(UserWarning, match=r"alone/model_0.pt: no config.json or training_config.json beside it"):
        assert gate_env_config(3, "cpu", 7, str(alone)).actions.offset == (1.2, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gate_env_config(3, "cpu", 7, os.path.join(run, "model_0.pt"))


def test_cli_train_high_resumes_with_the_command_mapping_the_checkpoint_was_trained_with(low_ckpt, tmp_path):
    """`train high --checkpoint` keeps what the policy's outputs mean: a run of the default offset would shift every
    command the resumed actor gives by the offsets' difference. --set still overrides the recorded mapping."""
    cfg = small_cfg()
    cfg.record_inner_trace = False
    cfg.actions.offset, cfg.decimation = (1.4, 0.0), 4
    run = train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path), run_name="m")

    def resumed_config(name, *more):
        root = tmp_path / name
        args = _parser().parse_args(["train-high", "--checkpoint", os.path.join(run, "model_0.pt"),
                                     "--num-envs", "2", "--max-iterations", "1", "--runner-set",
                                     "num_steps_per_env=4", "--log-root", str(root), *more])
        assert args.func(args) == 0
        (folder,) = os.listdir(root)
        return json.load(open(root / folder / "config.json"))

    def resumed_env(name, *more):
        return resumed_config(name, "--low", str(low_ckpt), *more)["env"]

    recorded = resumed_env("plain")
    assert recorded["actions"]["offset"] == [1.4, 0.0] and recorded["decimation"] == 4
    # without --low a resume goes on over the low level the checkpoint's run recorded
    assert resumed_config("own_low")["low_checkpoint"] == json.load(open(os.path.join(run, "config.json")))[
        "low_checkpoint"] == str(low_ckpt)
    overridden = resumed_env("set", "--set", "actions.offset=(1.3,0.0)")
    assert overridden["actions"]["offset"] == [1.3, 0.0] and overridden["decimation"] == 4


def test_success_needs_the_frame_cleared_and_the_post_passage_run_to_end_without_a_fall():
    from consjump.envs.gate_env import succeeded

    cleared, fell, timeout = (np.array(x, np.float32) for x in ([1, 1, 1, 0], [0, 1, 0, 0], [0, 0, 1, 0]))
    np.testing.assert_array_equal(succeeded(cleared, fell, timeout), [1, 0, 0, 0])
    assert succeeded(torch.tensor(1.0), torch.tensor(0.0), torch.tensor(0.0)) == 1.0


def test_stuck_is_a_pass_whose_run_out_ended_in_the_frame():
    from consjump.envs.gate_env import stuck_in_frame

    # success; stuck; passed and fell; passed, the time limit; a miss
    passed, cleared, fell, timeout = (np.array(x, np.float32) for x in (
        [1, 1, 1, 1, 0], [1, 0, 0, 0, 0], [0, 0, 1, 0, 0], [0, 0, 0, 1, 0]))
    np.testing.assert_array_equal(stuck_in_frame(passed, cleared, fell, timeout), [0, 1, 0, 0, 0])


def test_widened_checkpoint_acts_as_before_and_resumes_with_the_gate_distance(low_ckpt, tmp_path):
    from consjump.envs.gate_env import gate_env_config
    from consjump.training import widen

    cfg = small_cfg()
    cfg.record_inner_trace = False
    run = train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path), run_name="spec")
    wide = tmp_path / "wide" / "wide.pt"
    wide.parent.mkdir()
    assert widen.main([os.path.join(run, "model_0.pt"), str(wide)]) == 0
    # the run's config goes beside it, with the distance on: eval reads the input size, train high the scale
    recorded = json.loads((wide.parent / "config.json").read_text())
    source = json.loads(open(os.path.join(run, "config.json")).read())
    assert recorded["env"]["gate_distance_obs"] is True and source["env"]["gate_distance_obs"] is False
    assert recorded["env"]["rewards"] == source["env"]["rewards"]
    assert os.path.samefile(recorded["low_checkpoint"], low_ckpt)
    assert gate_env_config(2, "cpu", 0, str(wide)).gate_distance_obs
    with pytest.raises(ValueError, match="already holds .*config.json"):  # a second copy would share that config
        widen.main([os.path.join(run, "model_0.pt"), str(wide.parent / "again.pt")])
    assert sorted(os.listdir(wide.parent)) == ["config.json", "wide.pt"]
    ckpt = torch.load(wide, weights_only=True)
    assert ckpt["actor_state_dict"]["mlp.0.weight"].shape == (512, ge.policy_dim(True)) == (512, 39)
    assert ckpt["critic_state_dict"]["mlp.0.weight"].shape == (512, ge.critic_dim(True)) == (512, 42)
    # the new input has no say yet: same actions for any distance, as the original on SPEC's o_H
    obs = torch.randn(5, ge.POLICY_DIM)
    before = load_high_level_policy(os.path.join(run, "model_0.pt"))(obs)
    after = load_high_level_policy(wide, gate_distance_obs=True)
    for distance in (0.0, 3.0, 6.0):
        with_distance = torch.cat([obs, torch.full((5, 1), distance)], 1)
        torch.testing.assert_close(after(with_distance), before, rtol=1e-5, atol=1e-6)
    # and it resumes into an env that appends the distance; the run records it, which eval and demo read
    cfg.gate_distance_obs = True
    run2 = train_high(str(low_ckpt), cfg, tiny_runner_cfg(), 1, log_root=str(tmp_path), run_name="wide",
                      resume_from=str(wide))
    assert torch.load(os.path.join(run2, "model_1.pt"), weights_only=True)["iter"] == 1
    assert gate_env_config(2, "cpu", 0, os.path.join(run2, "model_1.pt")).gate_distance_obs
    assert not gate_env_config(2, "cpu", 0, os.path.join(run, "model_0.pt")).gate_distance_obs
    with pytest.raises(ValueError, match="'actor' observation size mismatch: checkpoint has 39"):
        widen.main([str(wide), str(tmp_path / "twice.pt")])


def test_widened_config_makes_a_relative_low_level_path_absolute():
    from consjump.training.widen import widened_config

    shipped = {"low_checkpoint": "../low/policy.pt", "env": {"gate_distance_obs": False}}
    out = widened_config(shipped, "/repo/checkpoints/high/training_config.json", "/repo/checkpoints/high/policy.pt")
    assert out["low_checkpoint"] == "/repo/checkpoints/low/policy.pt"
    assert out["env"]["gate_distance_obs"] is True and out["widened_from"] == "/repo/checkpoints/high/policy.pt"
    assert shipped == {"low_checkpoint": "../low/policy.pt", "env": {"gate_distance_obs": False}}  # not mutated


def test_cli_train_high_with_missing_low_checkpoint(tmp_path):
    args = _parser().parse_args(["train-high", "--low", str(tmp_path / "missing.pt"), "--log-root", str(tmp_path)])
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        args.func(args)
    assert not os.listdir(tmp_path)  # no run folder for a run that never started
    args = _parser().parse_args(["train-high", "--log-root", str(tmp_path)])
    with pytest.raises(ValueError, match="--low CHECKPOINT is required"):
        args.func(args)
    assert not os.listdir(tmp_path)


def test_cli_demo_names_the_missing_shipped_policy(tmp_path, low_ckpt):
    args = _parser().parse_args(["demo", "--low", str(low_ckpt), "--high", str(tmp_path / "high.pt")])
    with pytest.raises(FileNotFoundError, match="high-level policy not found: .*high.pt"):
        args.func(args)


def test_gate_policy_finds_the_low_level_it_was_trained_over(tmp_path):
    from consjump.demo import DEFAULT_LOW

    high = tmp_path / "high" / "policy.pt"
    high.parent.mkdir()
    high.write_bytes(b"")
    (tmp_path / "high" / "low_policy.pt").write_bytes(b"")
    assert gate_cli.resolve_low_checkpoint(str(high), None) == str(DEFAULT_LOW)  # nothing recorded
    shipped = tmp_path / "high" / "training_config.json"
    shipped.write_text(json.dumps({"low_checkpoint": "low_policy.pt"}))  # relative to the file's folder
    assert gate_cli.resolve_low_checkpoint(str(high), None) == str(tmp_path / "high" / "low_policy.pt")
    assert gate_cli.resolve_low_checkpoint(str(high), "given.pt") == "given.pt"
    run_low = tmp_path / "run_low.pt"
    run_low.write_bytes(b"")
    (tmp_path / "high" / "config.json").write_text(json.dumps({"low_checkpoint": str(run_low)}))  # a run's, absolute
    assert gate_cli.resolve_low_checkpoint(str(high), None) == str(run_low)
    run_low.unlink()
    with pytest.raises(FileNotFoundError, match=r"config.json: low_checkpoint .*run_low.pt.* not found"):
        gate_cli.resolve_low_checkpoint(str(high), None)


# -- evaluation ---------------------------------------------------------------------------------------------------
def test_suites_are_seeded_and_shaped_as_specified():
    from consjump.config import GateConfig
    from consjump.evaluation.gate_suites import build_suite

    g = GateConfig()
    lateral = build_suite("lateral", g, 5, 0)
    np.testing.assert_allclose(lateral.gates[:, 1], np.repeat(1.4 - 0.4 * np.arange(8), 2), atol=1e-6)
    random_a, random_b = build_suite("random", g, 50, 7), build_suite("random", g, 50, 7)
    np.testing.assert_array_equal(random_a.gates, random_b.gates)
    assert not np.array_equal(random_a.gates, build_suite("random", g, 50, 8).gates)
    height = build_suite("height", g, 6, 0)
    np.testing.assert_allclose(height.gates[[0, -1], 2], g.z, atol=1e-6)
    moving = build_suite("moving", g, 40, 0)
    assert ((np.abs(moving.shift_y) >= 0.3) & (np.abs(moving.shift_y) <= 0.6)).all()
    np.testing.assert_allclose(moving.trigger_distance, 0.5 * moving.gates[:, 0], rtol=1e-6)
    with pytest.raises(ValueError, match="unknown suite 'stairs'"):
        build_suite("stairs", g, 5, 0)


def test_outcomes_binned_by_lower_bar_height():
    from consjump.evaluation.gate_suites import by_lower_bar

    def row(cz, l_in, success=False, fell=0.0, missed=0.0, timeout=0.0, passed=None):
        passed = float(not missed) if passed is None else passed
        return {"gate": [3.0, 0.0, cz, l_in + 0.2, l_in, 0.05], "success": success, "fell": fell, "missed": missed,
                "timeout": timeout, "passed": passed, "cleared": float(success)}

    # lower edges 0.27, 0.28, 0.28 -> bin [0.25, 0.3); 0.12 -> [0.1, 0.15); 0.30 exactly -> [0.3, 0.35); the third
    # passed but its run-out ended in the frame (stuck), the fifth's time ran out before the plane
    rows = [row(0.55, 0.56, success=True), row(0.58, 0.60, fell=1.0), row(0.57, 0.58), row(0.50, 0.76, missed=1.0),
            row(0.60, 0.60, timeout=1.0, passed=0.0)]
    bins = by_lower_bar(rows)
    assert [b["lower_bar_m"] for b in bins] == [[0.1, 0.15], [0.25, 0.3], [0.3, 0.35]]
    assert [b["episodes"] for b in bins] == [1, 3, 1]
    assert [b["success_rate"] for b in bins] == [0.0, pytest.approx(1 / 3), 0.0]
    assert [(b["falls"], b["misses"], b["timeouts"], b["stuck"]) for b in bins] == [(0, 1, 0, 0), (1, 0, 0, 1),
                                                                                    (0, 0, 1, 0)]


def test_success_interval_is_the_wilson_score_interval():
    """Against the interval's definition: the rates p with (p_hat - p)^2 = z^2 p (1 - p) / n, the roots of a
    quadratic, and the textbook values of 0/10 and 50/100."""
    from consjump.evaluation.gate_suites import outcome_counts, wilson_interval

    z = 1.96
    for k, n in [(644, 1000), (3, 200), (199, 200), (7, 16)]:
        p_hat = k / n
        roots = np.sort(np.roots([1 + z * z / n, -(2 * p_hat + z * z / n), p_hat * p_hat]).real)
        np.testing.assert_allclose(wilson_interval(k, n, z), roots, rtol=1e-9)
    np.testing.assert_allclose(wilson_interval(0, 10), (0.0, z * z / (10 + z * z)), atol=1e-12)
    np.testing.assert_allclose(wilson_interval(50, 100), (0.40383, 0.59617), atol=5e-6)
    assert wilson_interval(16, 16)[1] == 1.0
    rows = [{"success": s, "fell": 0.0, "missed": float(not s), "timeout": 0.0, "passed": float(s), "cleared": float(s)}
            for s in (True, True, False, True)]
    assert outcome_counts(rows)["success_rate_ci95"] == pytest.approx(list(wilson_interval(3, 4)))
    with pytest.raises(ValueError, match="at least one episode, got 0"):
        wilson_interval(0, 0)


def test_passes_in_flight_count_only_crossings_with_a_take_off():
    from consjump.evaluation.gate_suites import approach_bin_names, summarise

    def row(passed, take_off, success):
        return {"gate": [3.0, 0.0, 0.55, 0.8, 0.6, 0.05], "passed": passed, "cleared": float(success),
                "take_off_distance": take_off, "success": success, "fell": float(passed and not success),
                "missed": float(not passed),
                "timeout": 0.0, "collisions": 0.0, "contact_time": 0.0, "airborne_time": 0.3, "peak_speed": 2.0,
                "min_clearance": 0.01, "v_x_cmd_by_distance": empty, "speed_by_distance": empty}

    empty = dict.fromkeys(approach_bin_names())

    # in flight and landed; in flight and fell; passed with a foot down (NaN in memory, null from JSON); missed
    rows = [row(1.0, 0.4, True), row(1.0, 0.2, False), row(1.0, float("nan"), True), row(1.0, None, True),
            row(0.0, float("nan"), False)]
    s = summarise(rows)
    assert (s["passes"], s["passes_in_flight"], s["successes_in_flight"]) == (4, 2, 1)
    assert s["mean_take_off_distance"] == pytest.approx(0.3)


def test_passes_binned_by_where_the_leap_began():
    from consjump.evaluation.gate_suites import by_take_off

    def row(passed, take_off, success):
        return {"passed": passed, "cleared": float(success), "take_off_distance": take_off, "success": success,
                "fell": float(passed and not success), "missed": float(not passed), "timeout": 0.0}

    # leaps from 0.05 (bin [0, 0.2)), 0.25 and 0.39 ([0.2, 0.4)), 0.61 m ([0.6, 0.8)) and -0.1 m ([-0.2, 0)) before
    # the plane; two passes with a foot down (NaN in memory, null from JSON); a miss, which is no pass
    rows = [row(1.0, 0.05, False), row(1.0, 0.25, True), row(1.0, 0.39, False), row(1.0, 0.61, True),
            row(1.0, -0.1, True), row(1.0, float("nan"), True), row(1.0, None, False), row(0.0, float("nan"), False)]
    split = by_take_off(rows)
    bins = split["in_flight"]
    assert [b["take_off_m"] for b in bins] == [[-0.2, 0.0], [0.0, 0.2], [0.2, 0.4], [0.6, 0.8]]
    assert [(b["episodes"], b["successes"], b["falls"]) for b in bins] == [(1, 1, 0), (1, 0, 1), (2, 1, 1), (1, 1, 0)]
    assert (split["foot_down"]["episodes"], split["foot_down"]["success_rate"]) == (2, 0.5)
    assert by_take_off(rows[:5])["foot_down"] is None


def test_approach_profile_bins_the_approach_of_the_first_episode():
    """Staged 50 Hz states of 3 worlds over two high-level steps of 2 inner steps each, against hand-binned means:
    world 0 walks in from 3.2 m, world 1 is beside the gate (distance from the centre, not along x) and then
    passes the plane, world 2's episode ends at its first state (later states, of a new episode, are left out)."""
    from types import SimpleNamespace

    from consjump.evaluation.gate_suites import ApproachProfile, approach_bin_names, approach_summary

    gate = torch.tensor([[4.0, 0.0], [1.0, 0.8], [2.0, 0.0]])
    base_x = [[0.8, 0.3, 1.6], [1.0, 0.9, 1.7], [1.3, 1.05, 1.8], [1.6, 1.2, 1.9]]
    command = [[1.0, 2.0, 0.5], [1.2, 2.0, 0.5], [1.4, 2.2, 0.5], [1.6, 2.2, 0.5]]
    ended = [[0, 0, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0]]

    def state(k):
        pos = torch.zeros(3, 3)
        pos[:, 0] = torch.tensor(base_x[k])
        vel = torch.zeros(3, 3)
        vel[:, 0], vel[:, 1] = 0.5 * torch.tensor(command[k]), 0.1
        gates = torch.zeros(3, 6)
        gates[:, :2] = gate
        return {"gate": gates, "base_pos": pos, "base_vel": vel, "ended": torch.tensor(ended[k], dtype=torch.float),
                "command": torch.stack([torch.tensor(command[k]), torch.zeros(3)], 1)}

    profile = ApproachProfile(3)
    for step in range(2):
        states = [state(2 * step), state(2 * step + 1)]
        profile.add(SimpleNamespace(inner_trace={key: torch.stack([st[key] for st in states]) for key in states[0]}))
    rows = profile.rows(3)
    names = approach_bin_names()
    assert names == ["0-0.5 m", "0.5-1 m", "1-2 m", "2-3 m", ">=3 m"]
    speed = lambda cmd: float(np.hypot(0.5 * cmd, 0.1))  # noqa: E731
    # world 0: distances 3.2, 3.0 (>= 3 m), 2.7, 2.4 (2-3 m)
    assert rows[0]["v_x_cmd_by_distance"] == pytest.approx({**dict.fromkeys(names), ">=3 m": 1.1, "2-3 m": 1.5})
    assert rows[0]["speed_by_distance"][">=3 m"] == pytest.approx((speed(1.0) + speed(1.2)) / 2)
    # world 1: distances hypot(0.7, 0.8) = 1.06 (1-2 m), hypot(0.1, 0.8) = 0.81 (0.5-1 m), then beyond the plane
    assert rows[1]["v_x_cmd_by_distance"] == pytest.approx({**dict.fromkeys(names), "1-2 m": 2.0, "0.5-1 m": 2.0})
    assert rows[2]["v_x_cmd_by_distance"] == pytest.approx({**dict.fromkeys(names), "0-0.5 m": 0.5})
    summary = approach_summary(rows)
    assert summary["0.5-1 m"] == {"episodes": 1, "v_x_cmd": pytest.approx(2.0), "speed": pytest.approx(speed(2.0))}
    assert summary["1-2 m"]["episodes"] == 1 and summary["0-0.5 m"]["v_x_cmd"] == pytest.approx(0.5)
    assert summary["2-3 m"]["v_x_cmd"] == pytest.approx(1.5)


def test_evaluate_writes_report_and_plots(spy_env, tmp_path):
    from consjump.evaluation.gate_suites import evaluate

    env, _ = spy_env
    report = evaluate(env, lambda obs: torch.tensor([[1.0, 0.0]]).expand(obs.shape[0], 2), ["random", "height"], 2,
                      seed=0, out_dir=tmp_path)
    assert set(report["suites"]) == {"random", "height"} and len(report["episodes"]) == 4
    saved = json.load(open(tmp_path / "report.json"))
    assert saved["suites"]["random"]["episodes"] == 2
    assert sum(b["episodes"] for b in saved["suites"]["random"]["by_lower_bar"]) == 2
    take_off = saved["suites"]["random"]["by_take_off"]
    assert sum(b["episodes"] for b in take_off["in_flight"]) + (take_off["foot_down"] or {"episodes": 0})["episodes"] \
        == saved["suites"]["random"]["passes"]
    assert 1 <= saved["suites"]["random"]["approach"][">=3 m"]["episodes"] <= 2  # gates 1.2 .. 6 m ahead
    for row in saved["episodes"]:
        assert set(row) >= {"success", "collisions", "contact_time", "take_off_distance", "airborne_time",
                            "peak_speed", "min_clearance"}
    assert "height_take_off_distance.png" in report["plots"]
    assert all((tmp_path / name).is_file() for name in report["plots"])
