"""`consjump train low` end to end on CPU: 8 worlds, 2 iterations, checkpoint, resume."""

import glob
import json
import os

import pytest
import torch

from consjump.cli import main
from consjump.motions import synth
from consjump.training.checkpoints import load_checkpoint


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = str(tmp_path_factory.mktemp("logs"))
    torch.set_num_threads(1)
    args = ["train", "low", "--num-envs", "8", "--max-iterations", "2", "--log-root", root, "--run-name", "a",
            "--runner-set", "save_interval=1", "--set", "rewards.style_ratio=0.3"]
    assert main(args) == 0
    (run,) = glob.glob(os.path.join(root, "*_a"))
    return root, run


def test_run_folder_has_checkpoints_config_and_events(first_run):
    _, run = first_run
    names = sorted(os.listdir(run))
    assert "config.json" in names and "model_1.pt" in names
    assert any(n.startswith("events.out.tfevents") for n in names)
    cfg = json.load(open(os.path.join(run, "config.json")))
    assert cfg["env"]["sim"]["num_envs"] == 8
    assert cfg["motions"] == f"built-in, synthesis version {synth.SYNTH_VERSION}, seed {cfg['env']['sim']['seed']}"
    assert "jump_2.2" in cfg["motion_clips"]
    assert cfg["runner"]["algorithm"]["amp_cfg"]["style_reward_coef"] == cfg["env"]["rewards"]["style_ratio"] == 0.3
    ckpt = load_checkpoint(os.path.join(run, "model_1.pt"), {"actor": 45, "critic": 48, "amp": 43})
    assert ckpt["iter"] == 1 and "amp_discriminator_state_dict" in ckpt
    # kept out of checkpoints for size: the replay buffer refills and the discriminator's Adam moments restart
    assert "amp_replay_buffer" not in ckpt and "amp_optimizer_state_dict" not in ckpt
    assert os.path.getsize(os.path.join(run, "model_1.pt")) < 10 * 2**20


def test_resume_restores_state_and_continues(first_run, capsys):
    root, run = first_run
    before = torch.load(os.path.join(run, "model_1.pt"), weights_only=True)
    capsys.readouterr()
    assert main(["train", "low", "--num-envs", "4", "--max-iterations", "1", "--log-root", root, "--resume",
                 "--load-run", os.path.basename(run), "--run-name", "b", "--runner-set", "save_interval=1"]) == 0
    # run a's --set is not repeated: the resume says which recorded setting it trains under no longer
    err = capsys.readouterr().err
    assert "was trained under other settings" in err and "rewards.style_ratio: 0.3 -> 0.2" in err
    assert "num_envs" not in err  # per-process settings (8 worlds then, 4 now) may change freely
    (resumed,) = glob.glob(os.path.join(root, "*_b"))
    cfg = json.load(open(os.path.join(resumed, "config.json")))
    assert cfg["resumed_from"].endswith("model_1.pt")
    after = torch.load(os.path.join(resumed, "model_2.pt"), weights_only=True)
    assert after["iter"] == 2
    # the resumed run trained on from the loaded weights: same shapes, changed values
    w0, w1 = before["actor_state_dict"]["mlp.0.weight"], after["actor_state_dict"]["mlp.0.weight"]
    assert w0.shape == w1.shape and not torch.equal(w0, w1)


def test_min_action_std_floors_the_noise_the_policy_samples_with(first_run, capsys):
    """--min-action-std is the std rsl_rl samples and logs with while the learned std sits below it; the learned
    parameter stays where it was (a clamped std has no gradient; only the resumed Adam moments nudge it), so removing
    the floor gives back the policy's own noise."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    root, run = first_run
    assert main(["train", "low", "--num-envs", "8", "--max-iterations", "1", "--log-root", root, "--checkpoint",
                 os.path.join(run, "model_1.pt"), "--run-name", "floor", "--runner-set", "save_interval=1",
                 "--reset-action-std", "0.05", "--min-action-std", "0.2"]) == 0
    (floored,) = glob.glob(os.path.join(root, "*_floor"))
    cfg = json.load(open(os.path.join(floored, "config.json")))
    assert cfg["runner"]["actor"]["distribution_cfg"]["std_range"] == [0.2, 1.0e6]
    events = EventAccumulator(floored)
    events.Reload()
    assert [e.value for e in events.Scalars("Policy/mean_std")] == [pytest.approx(0.2)]
    after = torch.load(os.path.join(floored, "model_2.pt"), weights_only=True)
    assert torch.allclose(after["actor_state_dict"]["distribution.std_param"], torch.full((12,), 0.05), atol=1e-3)
    runs = sorted(os.listdir(root))
    assert main(["train", "low", "--num-envs", "8", "--max-iterations", "1", "--log-root", root,
                 "--min-action-std", "0"]) == 2
    assert "--min-action-std must be positive, got 0.0" in capsys.readouterr().err
    assert sorted(os.listdir(root)) == runs  # refused before a run folder was made


def test_freeze_actor_normalizer_keeps_the_checkpoints_input_scaling(first_run, capsys):
    """With --freeze-actor-normalizer a resumed run's actor normalises its inputs as the checkpoint did, while its
    weights and the critic's normaliser learn on; without it the actor's running mean moves with the new rollouts."""
    root, run = first_run
    start = os.path.join(run, "model_1.pt")
    before = torch.load(start, weights_only=True)
    for frozen in (True, False):
        name = f"frozen{frozen}"
        assert main(["train", "low", "--num-envs", "8", "--max-iterations", "1", "--log-root", root, "--checkpoint",
                     start, "--run-name", name, "--runner-set", "save_interval=1"]
                    + ["--freeze-actor-normalizer"] * frozen) == 0
        (folder,) = glob.glob(os.path.join(root, f"*_{name}"))
        assert json.load(open(os.path.join(folder, "config.json")))["frozen_actor_normalizer"] is frozen
        after = torch.load(os.path.join(folder, "model_2.pt"), weights_only=True)
        actor0, actor1 = before["actor_state_dict"], after["actor_state_dict"]
        assert not torch.equal(actor0["mlp.0.weight"], actor1["mlp.0.weight"])
        assert torch.equal(actor0["obs_normalizer._mean"], actor1["obs_normalizer._mean"]) is frozen
        assert bool(actor1["obs_normalizer.count"] == actor0["obs_normalizer.count"]) is frozen
        assert after["critic_state_dict"]["obs_normalizer.count"] > before["critic_state_dict"]["obs_normalizer.count"]
    runs = sorted(os.listdir(root))
    capsys.readouterr()
    assert main(["train", "low", "--num-envs", "8", "--max-iterations", "1", "--log-root", root,
                 "--freeze-actor-normalizer"]) == 2
    assert "--freeze-actor-normalizer keeps a checkpoint's input scaling: give --checkpoint" in capsys.readouterr().err
    assert sorted(os.listdir(root)) == runs  # refused before a run folder was made


def test_resume_without_runs_fails_clearly(tmp_path, capsys):
    assert main(["train", "low", "--resume", "--log-root", str(tmp_path)]) == 2
    assert "no run with a model_<it>.pt" in capsys.readouterr().err


@pytest.mark.parametrize("std_type", ["scalar", "log"])
def test_reset_action_std_sets_the_sampling_noise(std_type):
    from types import SimpleNamespace

    from rsl_rl.modules.distribution import GaussianDistribution

    from consjump.training.runs import set_action_std

    dist = GaussianDistribution(2, init_std=0.01, std_type=std_type)
    runner = SimpleNamespace(alg=SimpleNamespace(actor=SimpleNamespace(distribution=dist)))
    set_action_std(runner, [0.25, 0.4])
    dist.update(torch.zeros(3, 2))
    assert torch.allclose(dist.std, torch.tensor([[0.25, 0.4]] * 3))
    set_action_std(runner, [0.3])  # one value for every action
    dist.update(torch.zeros(1, 2))
    assert torch.allclose(dist.std, torch.tensor([[0.3, 0.3]]))
    for bad in ([0.1, 0.2, 0.3], [0.0]):
        with pytest.raises(ValueError, match="--reset-action-std: give 1 or 2 positive values"):
            set_action_std(runner, bad)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_stop_signal_saves_the_current_iteration(tmp_path, sig):
    """Ctrl-C and SIGTERM (`kill`, `timeout`, a scheduler's pre-emption) both end `learn` with model_<it>.pt in the
    run folder; the process's own SIGTERM handler is back afterwards, and a rank without a run folder saves nothing."""
    import signal
    import time
    from types import SimpleNamespace

    from consjump.training.runs import learn

    saved = []

    def stopped_learn(num_learning_iterations):
        runner.current_learning_iteration = 12
        os.kill(os.getpid(), getattr(signal, sig))
        time.sleep(2)  # the handler interrupts this sleep
        raise AssertionError("the signal did not stop training")

    def outside_learn(signum, frame):  # the process's own handler, which learn must set aside and put back
        raise AssertionError("SIGTERM reached the handler outside learn")

    runner = SimpleNamespace(device="cpu", current_learning_iteration=0, learn=stopped_learn, save=saved.append)
    before = signal.signal(signal.SIGTERM, outside_learn)
    # Python's own Ctrl-C handler, which a process started in the background of a shell script lacks (bash has it
    # ignore SIGINT there); learn relies on it for SIGINT as `timeout -s INT` sends it
    before_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        learn(runner, str(tmp_path), 100, None)
        assert saved == [os.path.join(str(tmp_path), "model_12.pt")]
        assert signal.getsignal(signal.SIGTERM) is outside_learn
        learn(runner, None, 100, None)
        assert len(saved) == 1
    finally:
        signal.signal(signal.SIGTERM, before)
        signal.signal(signal.SIGINT, before_int)
