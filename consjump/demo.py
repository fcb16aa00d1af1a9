"""`consjump demo`: the shipped hierarchy (low-level skills + gate policy) on a handful of random gates, on the CPU
by default. Prints success, collisions and airborne time per gate and writes a 50 Hz rollout file for the viewer."""

from __future__ import annotations

from pathlib import Path

import torch

from consjump.envs.gate_env import GateEnv, gate_env_config, load_high_level_policy
from consjump.evaluation.gate_suites import build_suite, episode_outcome, first_episodes, stuck
from consjump.kernels import gate_events as ge
from consjump.policy import load_low_level_policy, torch_device
from consjump.rollout import ModelDescription, PolicyGroup, RolloutRecorder, event_mask, sim_step_arrays

REPO = Path(__file__).resolve().parent.parent
DEFAULT_LOW = REPO / "checkpoints" / "low" / "policy.pt"
DEFAULT_HIGH = REPO / "checkpoints" / "high" / "policy.pt"


def require_file(path: Path, what: str, flag: str) -> Path:
    if not path.is_file():
        raise FileNotFoundError(f"{what} not found: {path} (train one and ship it there, or pass {flag} PATH)")
    return path


class _Recorder:
    """GateEnv.on_inner_step hook: one rollout row per low-level step, with passage, collision, fall and reset
    events derived from the env's episode columns."""

    def __init__(self, env: GateEnv, info: dict):
        self.rec = RolloutRecorder(ModelDescription.from_model(env.sim.model, env.sim.layout.bodies_per_world),
                                   env.num_envs, env.low_dt, policies=[PolicyGroup("consjump", range(env.num_envs),
                                                                                   "low + high checkpoints")],
                                   reward_terms=env.reward_names, hl_action_names=("v_x_cmd", "w_z_cmd"), info=info)
        self.prev = env.ep_t.clone()

    def __call__(self, env: GateEnv, k: int) -> None:
        ep = env.ep_t
        events = event_mask({"passage": ep[:, ge.PASSED] > self.prev[:, ge.PASSED],
                             "gate_collision": env.sim.gate_contact_points.numpy() > 0,
                             "fall": ep[:, ge.FELL] > self.prev[:, ge.FELL],
                             "reset": ep[:, ge.TIME] < self.prev[:, ge.TIME]})
        self.prev = ep.clone()
        self.rec.record_step(**sim_step_arrays(env.sim), command=env.low.commands_t, hl_action=env.actions_t,
                             reward_terms=env.terms_t, events=events)


def run_demo_episodes(low: str | Path, high: str | Path, gates: int = 4, device: str = "cpu", seed: int = 0,
                      out: str | Path | None = None) -> list[dict]:
    """One episode per gate, all in parallel; returns per-gate rows and writes the rollout to `out`."""
    if gates <= 0:
        raise ValueError(f"--gates must be positive, got {gates}")
    cfg = gate_env_config(gates, device, seed, high)
    env = GateEnv(cfg, load_low_level_policy(low, device=torch_device(device)))
    policy = load_high_level_policy(high, device=env.device, gate_distance_obs=cfg.gate_distance_obs)
    spec = build_suite("random", cfg.low.gate, gates, seed)
    obs = env.reset_with_gates(torch.from_numpy(spec.gates))
    recorder = _Recorder(env, {"low": str(low), "high": str(high), "seed": seed}) if out is not None else None
    env.on_inner_step = recorder
    stats, _ = first_episodes(env, policy, obs)
    env.on_inner_step = None
    if recorder is not None:
        recorder.rec.finish().save(out)
    return [{**episode_outcome(stats[i]), "gate": spec.gates[i].tolist()} for i in range(gates)]


def print_rows(rows: list[dict]) -> None:
    print(f"{'gate':>4}  {'x':>5} {'y':>6} {'z':>5} {'l_in':>5}  {'result':8} {'collisions':>10} "
          f"{'airborne (s)':>12}")
    for i, r in enumerate(rows):
        x, y, z, _, l_in, _ = r["gate"]
        result = "success" if r["success"] else ("fall" if r["fell"] else ("miss" if r["missed"] else
                                                  ("stuck" if stuck(r) else "timeout")))
        print(f"{i:>4}  {x:5.2f} {y:6.2f} {z:5.2f} {l_in:5.2f}  {result:8} {int(r['collisions']):>10} "
              f"{r['airborne_time']:12.2f}")
    print(f"{sum(r['success'] for r in rows)}/{len(rows)} gates passed")
