"""Run folders, resume resolution, config dumps, learning that a stop signal ends with a checkpoint, and multi-GPU
launching, shared by every trainer.

Layout, as legged_gym users expect: logs/<task>/<YYYY-mm-dd_HH-MM-SS>_<name>/ with model_<it>.pt,
config.json (the resolved configs) and TensorBoard events.

Multi-GPU: ``--gpus K`` re-runs the command through torchrun as K processes, one per CUDA device; launching with
``torchrun --nproc_per_node K -m consjump train ...`` directly works the same way. rsl_rl's runner then joins the
torch.distributed group (WORLD_SIZE, RANK, LOCAL_RANK from torchrun) and averages the gradients; only rank 0 writes
the run folder."""

from __future__ import annotations

import datetime
import glob
import json
import os
import re
import signal
import subprocess
import sys
import threading
from contextlib import contextmanager

import torch

from consjump.atomic import write_json
from consjump.config import parse_override
from consjump.training.critic_warmup import add_critic_warmup, check_warmup_iterations


def apply_runner_overrides(cfg: dict, overrides: list[str]) -> dict:
    """`key.sub=value` strings into the nested runner dict; keys must exist."""
    for item in overrides:
        (*parents, leaf), value = parse_override(item)
        target = cfg
        for p in parents:
            if not isinstance(target.get(p), dict):
                raise ValueError(f"runner override {item!r}: no section {p!r}")
            target = target[p]
        if leaf not in target:
            raise ValueError(f"runner override {item!r}: no key {leaf!r} (known: {sorted(target)})")
        target[leaf] = value
    return cfg


def runner_cfg_from_args(cfg: dict, args) -> dict:
    """The runner dict with the command line's --runner-set overrides, then --min-action-std as the floor of the
    policy's action noise (rsl_rl clamps its std to distribution_cfg.std_range on every draw). Without a floor PPO
    shrinks the noise at entropy_coef 0: 0.25 -> 0.08 in 374 low-level iterations (TRAINING.md, session 23)."""
    cfg = apply_runner_overrides(cfg, args.runner_set)
    if args.min_action_std is not None:
        if not args.min_action_std > 0.0:
            raise ValueError(f"--min-action-std must be positive, got {args.min_action_std}")
        cfg["actor"]["distribution_cfg"]["std_range"] = [args.min_action_std, 1.0e6]  # rsl_rl's own upper bound
    return cfg


EVAL_ROOT = os.path.join("logs", "eval")


def stamped_name(name: str) -> str:
    """<YYYY-mm-dd_HH-MM-SS>_<name> (the stamp alone without a name): folder names that sort by creation time."""
    stamp = datetime.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    return f"{stamp}_{name}" if name else stamp


def default_eval_dir(kind: str) -> str:
    """logs/eval/<stamp>_<kind>: the report folder of `consjump eval <kind>` when --out is not given."""
    return os.path.join(EVAL_ROOT, stamped_name(kind))


def make_run_dir(root: str, name: str) -> str:
    run_dir = os.path.join(root, stamped_name(name))
    os.makedirs(run_dir, exist_ok=False)
    return run_dir


def start_run_dir(root: str, name: str, config: dict) -> str | None:
    """On rank 0 (and in single-process runs): a new run folder with config.json (config plus the world size).

    Other ranks get None and write nothing: passed as the runner's log_dir, None also keeps rsl_rl's logger from
    writing TensorBoard events, git diffs and checkpoints there (it skips those on non-zero ranks anyway)."""
    if int(os.getenv("RANK", "0")) != 0:
        return None
    run_dir = make_run_dir(root, name)
    write_json(os.path.join(run_dir, "config.json"), {**config, "world_size": int(os.getenv("WORLD_SIZE", "1"))})
    return run_dir


RUN_CONFIG_NAMES = ("config.json", "training_config.json")  # a run folder's; a shipped policy's (checkpoints/*/)


def config_beside(checkpoint: str | os.PathLike) -> tuple[str | None, dict]:
    """The training config recorded beside a checkpoint (a run folder's config.json, else the training_config.json a
    shipped policy keeps beside it) as (path, parsed), or (None, {}): what exports and the gate tools read the
    training settings from."""
    folder = os.path.dirname(os.path.abspath(checkpoint))
    for name in RUN_CONFIG_NAMES:
        path = os.path.join(folder, name)
        if os.path.isfile(path):
            with open(path) as f:
                return path, json.load(f)
    return None, {}


# Settings that may differ between a run and the one it resumes without changing what is learnt.
_PER_PROCESS_SETTINGS = ("sim.num_envs", "sim.device", "sim.seed")


def settings_changed_since(checkpoint: str | os.PathLike, env_config: dict) -> list[str]:
    """The env settings (dotted names) where env_config, a run's asdict'ed env config, differs from the one the
    config beside `checkpoint` recorded, as "name: recorded -> now"; [] where none is recorded. A resume trains
    under the command line's settings (legged_gym's convention), so a resume without the --set of the run it
    continues would silently train the policy on other rewards."""
    _, recorded = config_beside(checkpoint)
    if "env" not in recorded:
        return []
    before, now = _flatten(recorded["env"]), _flatten(json.loads(json.dumps(env_config)))
    return [f"{name}: {before.get(name)} -> {now.get(name)}" for name in sorted(set(before) | set(now))
            if name not in _PER_PROCESS_SETTINGS and before.get(name) != now.get(name)]


def _flatten(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def recorded_low_checkpoint(config: str, training: dict) -> str | None:
    """The frozen low level a gate run's config (parsed `training`, read from the file `config`) records, as a path,
    or None: a relative `low_checkpoint` is relative to that file's folder, so a shipped gate policy names the low
    level it ships beside."""
    recorded = training.get("low_checkpoint")
    return os.path.join(os.path.dirname(config), recorded) if recorded else None


def _models(run: str) -> list[tuple[int, str]]:
    return [(int(m.group(1)), p) for p in glob.glob(os.path.join(run, "model_*.pt"))
            if (m := re.fullmatch(r"model_(\d+)\.pt", os.path.basename(p)))]


def latest_checkpoint(root: str, load_run: str | None = None) -> str:
    """model_<largest it>.pt of run folder `load_run` under root, or of the newest run that has one."""
    if load_run is not None:
        run = load_run if os.path.isdir(load_run) else os.path.join(root, load_run)
        models = _models(run)
        if not models:
            raise FileNotFoundError(f"--load-run: no model_<it>.pt in {run}")
        return max(models)[1]
    runs = sorted(d for d in glob.glob(os.path.join(root, "*")) if os.path.isdir(d))
    for run in reversed(runs):
        if models := _models(run):
            return max(models)[1]
    raise FileNotFoundError(f"--resume: no run with a model_<it>.pt under {root}")


def set_action_std(runner, std: list[float]) -> None:
    """Set the policy's action noise to `std` (one value for every action, or one per action). After a resume it
    reopens exploration that PPO has collapsed: the shipped gate policy's v_x noise had shrunk to 0.0015 m/s."""
    dist = runner.alg.actor.distribution
    n = dist.output_dim
    if len(std) not in (1, n) or min(std) <= 0.0:
        raise ValueError(f"--reset-action-std: give 1 or {n} positive values (the policy has {n} actions), got {std}")
    value = torch.tensor(std * n if len(std) == 1 else std, dtype=torch.float32)
    with torch.no_grad():
        if dist.std_type == "scalar":
            dist.std_param.copy_(value)
        else:
            dist.log_std_param.copy_(value.log())


# What a resume with a fresh critic loads: the actor (with its normaliser and action noise), the actor's share of the
# Adam state with the adapted learning rate (checkpoints.load_actor_optimizer_state) and the iteration count; the
# critic and its Adam moments start anew.
FRESH_CRITIC_LOAD = {"actor": True, "critic": False, "optimizer": False, "actor_optimizer": True, "iteration": True}


def check_resume_options(resume_from: str | None, fresh_critic: bool, critic_warmup: int,
                         frozen_normalizer: bool = False) -> None:
    """Refuse --fresh-critic, --critic-warmup and --freeze-actor-normalizer without a checkpoint to resume (trainers
    call it before they make a run folder, so a refused command leaves none behind)."""
    check_warmup_iterations(critic_warmup)
    if fresh_critic and resume_from is None:
        raise ValueError("--fresh-critic keeps the actor of a checkpoint: give --checkpoint or --resume")
    if critic_warmup and resume_from is None:
        raise ValueError("--critic-warmup trains a critic for a checkpoint's actor: give --checkpoint or --resume")
    if frozen_normalizer and resume_from is None:
        raise ValueError("--freeze-actor-normalizer keeps a checkpoint's input scaling: give --checkpoint or --resume")


def freeze_actor_normalizer(runner) -> None:
    """Stop the actor's running observation normaliser where the loaded checkpoint left it (rsl_rl's `until`).

    Why: a fine-tune on a narrower task moves the running mean and std towards that task's inputs, which re-maps
    every input of the skill the weights learnt. Under the gate policy's fast forward commands the v_x command's mean
    rose by 0.125 of its std in 1225 iterations at 4096 worlds, and the shipped weights with that normaliser tracked
    v_x with 0.117 m/s error instead of 0.063 (TRAINING.md, session 52). The critic's normaliser keeps learning: its
    inputs' scale shapes no skill."""
    actor = runner.alg.actor
    if not getattr(actor, "obs_normalization", False):
        raise ValueError("--freeze-actor-normalizer: this actor has no observation normaliser")
    norm = actor.obs_normalizer
    norm.until = int(norm.count)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


@contextmanager
def on_sigterm(handler):
    """Run the block with `handler` for SIGTERM (`kill`, `timeout`'s default, a scheduler's pre-emption notice), then
    put the previous handler back. Only the main thread may set handlers, and one installed outside Python
    (getsignal gives None) cannot be put back; in both cases the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGTERM) is None:
        yield
        return
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def learn(runner, run_dir: str | None, iterations: int, resume_from: str | None,
          action_std: list[float] | None = None, fresh_critic: bool = False, critic_warmup: int = 0,
          frozen_normalizer: bool = False) -> None:
    """runner.learn with resume (the loaded iteration is not repeated) and a checkpoint on Ctrl-C or SIGTERM into
    run_dir (rank 0's; None on the other ranks, which stop without saving). Every rank loads resume_from, so all
    start alike; action_std, if given, then replaces the policy's action noise (set_action_std); fresh_critic keeps
    only the actor of resume_from (FRESH_CRITIC_LOAD, and an AMP runner's discriminator), for a critic trained on
    other rewards or inputs; critic_warmup: the first that many iterations train the critic alone (critic_warmup.py);
    frozen_normalizer: the actor's observation normaliser stays as loaded (freeze_actor_normalizer)."""
    check_resume_options(resume_from, fresh_critic, critic_warmup, frozen_normalizer)
    if str(runner.device).startswith("cuda"):
        # TF32 matmuls: the PPO and discriminator updates are most of an iteration's time on the GPU, and RL
        # gradients do not need full FP32 mantissas (Isaac Lab's trainers leave this to the user; we choose it).
        torch.backends.cuda.matmul.allow_tf32 = True
    if resume_from is not None:
        # a GPU checkpoint resumes on CPU and back
        load_cfg = None
        if fresh_critic:  # an AMP runner keeps its discriminator: the style it rates is the actor's
            load_cfg = {**FRESH_CRITIC_LOAD, "amp": True} if hasattr(runner.alg, "discriminator") else FRESH_CRITIC_LOAD
        runner.load(resume_from, load_cfg, map_location=str(runner.device))
        runner.current_learning_iteration += 1
    if action_std is not None:
        set_action_std(runner, action_std)
    if frozen_normalizer:
        freeze_actor_normalizer(runner)
    if critic_warmup:
        add_critic_warmup(runner.alg, critic_warmup, runner.cfg["algorithm"]["learning_rate"])
    try:
        with on_sigterm(_interrupt):  # SIGTERM ends training as Ctrl-C does, with the checkpoint below
            runner.learn(num_learning_iterations=iterations)
    except KeyboardInterrupt:
        if run_dir is None:
            return
        path = os.path.join(run_dir, f"model_{runner.current_learning_iteration}.pt")
        runner.save(path)
        print(f"\ninterrupted: saved {path}")


def add_common_train_args(p, log_root: str, set_help: str) -> None:
    """The flags every `consjump train` task takes, named as legged_gym users expect."""
    p.add_argument("--num-envs", type=int, default=16, help="simulated worlds (per process with --gpus)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--gpus", type=int, default=1,
                   help="train on K CUDA devices, one process each on cuda:<rank> with its own --num-envs worlds and "
                        "seed --seed + rank, launched through torchrun (--device is then cuda)")
    p.add_argument("--max-iterations", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resume", action="store_true", help="continue from the newest run's last checkpoint")
    p.add_argument("--load-run", default=None, help=f"with --resume: the run folder (name under {log_root} or path)")
    p.add_argument("--checkpoint", default=None, help="continue from this checkpoint file")
    p.add_argument("--run-name", default="")
    p.add_argument("--log-root", default=log_root)
    p.add_argument("--headless", action="store_true", help="accepted for legged_gym habits; training never renders")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE", help=set_help)
    p.add_argument("--reset-action-std", type=float, nargs="+", default=None, metavar="STD",
                   help="set the policy's action noise std before training (one value, or one per action); with "
                        "--checkpoint it reopens exploration that PPO has collapsed")
    p.add_argument("--min-action-std", type=float, default=None, metavar="STD",
                   help="floor of the policy's action noise std while training (the learned std below it is clamped "
                        "up to it), so PPO cannot collapse exploration; evaluation uses the mean and is unaffected")
    p.add_argument("--fresh-critic", action="store_true",
                   help="with --checkpoint or --resume: keep the actor (with its Adam state and learning rate, and "
                        "an AMP run's discriminator), start the critic anew; a critic trained on other rewards or "
                        "inputs would mislead the actor (needed from a gate policy trained under another "
                        "rewards.scale, such as session 10's, and to take a plain low level under --under-gate)")
    p.add_argument("--critic-warmup", type=int, default=0, metavar="N",
                   help="with --checkpoint or --resume: the first N iterations train the critic alone (actor and "
                        "discriminator held, value loss unclipped, learning rate fixed), so that PPO's first actor "
                        "steps follow a fitted critic; use it with --fresh-critic")
    p.add_argument("--freeze-actor-normalizer", action="store_true",
                   help="with --checkpoint or --resume: the actor's observation normaliser keeps the checkpoint's "
                        "mean and std (the critic's learns on), so a fine-tune on a narrower task does not re-map "
                        "the inputs of the skill it starts from; give it at every resume of such a run")
    p.add_argument("--runner-set", action="append", default=[], metavar="KEY.SUB=VALUE",
                   help="rsl_rl runner config override, e.g. algorithm.learning_rate=5e-4")


def resume_checkpoint(args) -> str | None:
    """--checkpoint, else with --resume the last checkpoint of --load-run or of the newest run."""
    if args.checkpoint is None and args.resume:
        return latest_checkpoint(args.log_root, args.load_run)
    return args.checkpoint


def launch_ranks(args) -> int | None:
    """Multi-GPU entry of every trainer; call it before anything reads args.device or args.seed.

    Single process (no torchrun world, --gpus 1): returns None, args unchanged. --gpus K > 1 outside a world: runs
    this process's command line again through torchrun as K processes and returns torchrun's exit code. Inside a
    world (from --gpus, or a direct ``torchrun --nproc_per_node K -m consjump train ...``): gives this rank its
    device (cuda:<LOCAL_RANK>; CPU ranks, which rsl_rl's runner joins over gloo, stay on cpu) and seed
    (--seed + RANK, so the ranks' worlds differ), turns NVLink multicast off for NCCL, and returns None.
    """
    if args.gpus < 1:
        raise ValueError(f"--gpus must be positive, got {args.gpus}")
    world_size = int(os.getenv("WORLD_SIZE", "1"))
    if world_size > 1:
        _join_world(args, world_size)
        return None
    if args.gpus == 1:
        return None
    return _relaunch_through_torchrun(args.gpus)


def _relaunch_through_torchrun(num_gpus: int) -> int:
    """`torchrun --standalone --nproc_per_node K -m consjump <this command line> --device cuda`, waited for."""
    import torch

    visible = torch.cuda.device_count()
    if num_gpus > visible:
        shown = os.getenv("CUDA_VISIBLE_DEVICES")
        raise ValueError(f"--gpus {num_gpus}: only {visible} CUDA device(s) visible"
                         + (f" (CUDA_VISIBLE_DEVICES={shown})" if shown is not None else ""))
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={num_gpus}",
           "-m", "consjump", *sys.argv[1:], "--device", "cuda"]
    # A SIGTERM reaches only this process: hand it to torchrun, which passes it on to the ranks (learn).
    with subprocess.Popen(cmd) as proc, on_sigterm(lambda signum, frame: proc.send_signal(signal.SIGTERM)):
        while True:
            try:
                return proc.wait()
            except KeyboardInterrupt:
                # torchrun got the same Ctrl-C and passes it to the ranks; rank 0 saves a checkpoint, then all exit.
                continue


def _join_world(args, world_size: int) -> None:
    """This rank's device and seed on args; NCCL_NVLS_ENABLE=0 before rsl_rl's runner starts NCCL."""
    if args.gpus not in (1, world_size):
        raise ValueError(f"--gpus {args.gpus} inside a torchrun world of {world_size} processes: leave --gpus out "
                         "when launching with torchrun (its --nproc_per_node sets the number of processes)")
    rank, local_rank = int(os.environ["RANK"]), int(os.environ["LOCAL_RANK"])
    if args.device.startswith("cuda"):
        import torch

        visible = torch.cuda.device_count()
        if local_rank >= visible:
            raise ValueError(f"local rank {local_rank} has no CUDA device: {visible} visible")
        args.device = f"cuda:{local_rank}"
    elif args.device != "cpu":
        raise ValueError(f"--device {args.device!r}: multi-process training runs on cuda or cpu")
    # NVLink multicast (NVLS) can put shared GPUs out of service; NCCL reads this when rsl_rl creates the group.
    os.environ["NCCL_NVLS_ENABLE"] = "0"
    args.seed += rank
