"""Multi-process training on CPU: 2 gloo ranks of `consjump train low` on the real env stay in lockstep; the
--gpus launcher and the per-rank settings (device, seed, NCCL_NVLS_ENABLE) fail or apply as documented."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from argparse import Namespace

import pytest
import torch
from consjump.training import runs

from consjump.cli import main

NUM_ENVS, ITERATIONS, STEPS = 4, 2, 8
WORKER = os.path.join(os.path.dirname(__file__), "multi_rank_worker.py")


@pytest.fixture(scope="module")
def two_ranks(tmp_path_factory):
    """torchrun, 2 CPU ranks x 4 worlds, 2 iterations; returns (log root, rank states, seconds)."""
    out = tmp_path_factory.mktemp("ranks")
    root = str(out / "logs")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", WORKER, str(out),
           "train", "low", "--device", "cpu", "--num-envs", str(NUM_ENVS), "--max-iterations", str(ITERATIONS),
           "--seed", "3", "--log-root", root, "--run-name", "mg", "--runner-set", f"num_steps_per_env={STEPS}",
           "--runner-set", "algorithm.num_learning_epochs=2", "--runner-set", "algorithm.num_mini_batches=2"]
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    seconds = time.monotonic() - start
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    states = [torch.load(out / f"rank{r}.pt", weights_only=True) for r in range(2)]
    return root, states, seconds


@pytest.mark.parametrize("entry", ["actor_state_dict", "critic_state_dict", "amp_discriminator_state_dict",
                                   "optimizer_state_dict", "amp_optimizer_state_dict"])
def test_ranks_hold_identical_models_after_updates(two_ranks, entry):
    _, (rank0, rank1), _ = two_ranks
    flat0, flat1 = _tensors(rank0[entry]), _tensors(rank1[entry])
    assert flat0.keys() == flat1.keys() and flat0
    for key in flat0:
        assert torch.equal(flat0[key], flat1[key]), f"{entry}{key} differs between ranks"


def test_ranks_saw_their_own_worlds_and_pooled_the_statistics(two_ranks):
    _, (rank0, rank1), _ = two_ranks
    # seed + rank: each rank's replay buffer holds its own worlds' AMP pairs
    buf0, buf1 = rank0["replay_buffer"], rank1["replay_buffer"]
    assert buf0["size"] == buf1["size"] == ITERATIONS * STEPS * NUM_ENVS
    assert not torch.equal(buf0["states"], buf1["states"])
    # the normalisers (identical on both ranks, see above) counted both ranks' samples
    assert rank0["actor_state_dict"]["obs_normalizer.count"] == 2 * ITERATIONS * STEPS * NUM_ENVS
    d_steps, batch = 2 * 2, STEPS * NUM_ENVS // 2  # epochs x mini-batches; PPO's mini-batch size
    assert rank0["amp_discriminator_state_dict"]["normalizer.count"] == 2 * ITERATIONS * d_steps * 4 * batch


def test_only_rank_zero_wrote_a_run_folder(two_ranks):
    root, _, seconds = two_ranks
    (run,) = os.listdir(root)
    assert run.endswith("_mg")
    names = os.listdir(os.path.join(root, run))
    assert f"model_{ITERATIONS - 1}.pt" in names and any(n.startswith("events.out.tfevents") for n in names)
    with open(os.path.join(root, run, "config.json")) as f:
        cfg = json.load(f)
    assert cfg["world_size"] == 2 and cfg["env"]["sim"]["seed"] == 3
    print(f"2 gloo ranks: {seconds:.1f} s")


def _tensors(state, prefix: str = "") -> dict[str, torch.Tensor]:
    """Every tensor of a (nested) state dict by its path."""
    if isinstance(state, torch.Tensor):
        return {prefix: state}
    items = state.items() if isinstance(state, dict) else enumerate(state) if isinstance(state, list) else ()
    return {k: v for key, value in items for k, v in _tensors(value, f"{prefix}.{key}").items()}


def test_gpus_beyond_the_visible_devices_fails_clearly(monkeypatch, capsys):
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    assert main(["train", "low", "--gpus", "2"]) == 2
    assert "--gpus 2: only 1 CUDA device(s) visible" in capsys.readouterr().err


def test_gpus_relaunches_the_command_through_torchrun(monkeypatch):
    launched = []

    class FakePopen:
        def __init__(self, cmd):
            launched.append(cmd)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def wait(self):
            return 0

    monkeypatch.setattr(torch.cuda, "device_count", lambda: 4)
    monkeypatch.setattr(runs.subprocess, "Popen", FakePopen)
    monkeypatch.setattr(sys, "argv", ["consjump", "train", "low", "--gpus", "4", "--num-envs", "4096"])
    assert runs.launch_ranks(Namespace(gpus=4, device="cpu", seed=0)) == 0
    assert launched == [[sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=4",
                         "-m", "consjump", "train", "low", "--gpus", "4", "--num-envs", "4096", "--device", "cuda"]]


def test_rank_gets_its_device_seed_and_no_nvls(monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "4")
    monkeypatch.setenv("RANK", "3")
    monkeypatch.setenv("LOCAL_RANK", "3")
    monkeypatch.delenv("NCCL_NVLS_ENABLE", raising=False)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 4)
    args = Namespace(gpus=4, device="cuda", seed=10)
    assert runs.launch_ranks(args) is None
    assert (args.device, args.seed, os.environ["NCCL_NVLS_ENABLE"]) == ("cuda:3", 13, "0")
    cpu = Namespace(gpus=1, device="cpu", seed=0)
    runs.launch_ranks(cpu)
    assert (cpu.device, cpu.seed) == ("cpu", 3)
    with pytest.raises(ValueError, match="--gpus 2 inside a torchrun world of 4 processes"):
        runs.launch_ranks(Namespace(gpus=2, device="cuda", seed=0))
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    with pytest.raises(ValueError, match="local rank 3 has no CUDA device: 2 visible"):
        runs.launch_ranks(Namespace(gpus=1, device="cuda", seed=0))
