"""`consjump bench`: compile time, bare solver stepping and the full env step, measured separately."""

from __future__ import annotations

import time

import torch
import warp as wp

from consjump.config import LowLevelEnvConfig
from consjump.envs.low_level import LowLevelEnv
from consjump.envs.sim import Simulation, resolve_device
from consjump.kernels import actuator


def _rate(fn, steps: int, num_envs: int, device) -> float:
    wp.synchronize_device(device)
    t = time.perf_counter()
    for _ in range(steps):
        fn()
    wp.synchronize_device(device)
    return steps * num_envs / (time.perf_counter() - t)


def _used_memory(device) -> int | None:
    return device.total_memory - device.free_memory if device.is_cuda else None


def bench_bare_solver(cfg: LowLevelEnvConfig, steps: int) -> tuple[float, float]:
    """Env-steps/s of bare stepping: per env step, `substeps` solver steps, each after the PD kernel, in a graph;
    no observations, rewards, resets or torch. Two rates from one model and graph: first with the PD holding the
    nominal pose (without it the robot collapses into a pile of contacts), then tracking the same uniform actions
    as the full-step benchmark, so the solver does the flailing robots' work too (they are never reset: fallen ones
    lie in their contacts)."""
    sim = Simulation(cfg.sim, cfg.actuator, cfg.randomization, with_gate=cfg.gate.enabled)
    dev = sim.device

    def substeps():
        for k in range(sim.substeps):
            wp.launch(actuator.pd_torques, (sim.num_envs, 12), [
                sim.state_0.joint_q, sim.state_0.joint_qd, sim.target_prev, sim.target_new, sim.delay_substeps, k,
                cfg.actuator.kp, cfg.actuator.kd, sim.motor_strength, sim.motor_offset, sim.motor_limits,
                sim.torques, sim.control.joint_f])
            sim.solver.step(sim.state_0, sim.state_1, sim.control, sim.contacts, sim.physics_dt)
            sim.state_0, sim.state_1 = sim.state_1, sim.state_0

    actions = wp.to_torch(sim.actions)
    gen = torch.Generator(device=actions.device).manual_seed(cfg.sim.seed)
    with wp.ScopedDevice(dev):
        substeps()
        run = substeps
        if cfg.sim.use_graph:
            with wp.ScopedCapture(device=dev) as cap:
                substeps()
            run = lambda: wp.capture_launch(cap.graph)  # noqa: E731
        run()
        nominal = _rate(run, steps, sim.num_envs, dev)

        def random_step():
            actions.uniform_(-1.0, 1.0, generator=gen)
            sim.latch_actions()
            run()

        return nominal, _rate(random_step, steps, sim.num_envs, dev)


def bench_env(cfg: LowLevelEnvConfig, steps: int) -> dict:
    """Build the env (compile + capture), then time the full step with random actions."""
    dev = resolve_device(cfg.sim.device)
    mem0 = _used_memory(dev)
    t = time.perf_counter()
    env = LowLevelEnv(cfg)
    build_s = time.perf_counter() - t
    gen = torch.Generator(device=env.device).manual_seed(cfg.sim.seed)
    actions = torch.empty(env.num_envs, env.num_actions, device=env.device)

    def step():
        actions.uniform_(-1.0, 1.0, generator=gen)
        env.step(actions)

    t = time.perf_counter()
    step()
    wp.synchronize_device(dev)
    first_step_s = time.perf_counter() - t
    rate = _rate(step, steps, env.num_envs, dev)
    mem1 = _used_memory(dev)
    # the same step with zero actions: robots stand, so the solver sees the contacts of the bare benchmark
    env.reset_worlds(torch.ones(env.num_envs, dtype=torch.bool, device=env.device))
    actions.zero_()
    standing = _rate(lambda: env.step(actions), steps, env.num_envs, dev)
    out = {"build_s": build_s, "first_step_s": first_step_s, "env_steps_per_s": rate,
           "standing_env_steps_per_s": standing, "non_finite_resets": env.non_finite_resets,
           "epa_horizon_events": env.sim.epa_horizon_events}
    if mem0 is not None:
        out["gpu_mem_mib_per_1000_worlds"] = (mem1 - mem0) / 2**20 / env.num_envs * 1000
    return out


def run_bench(cfg: LowLevelEnvConfig, steps: int) -> dict:
    env = bench_env(cfg, steps)
    bare, bare_random = bench_bare_solver(cfg, steps)
    return {
        "device": str(resolve_device(cfg.sim.device)),
        "device_name": resolve_device(cfg.sim.device).name,
        "num_envs": cfg.sim.num_envs,
        "steps": steps,
        "compile_and_build_s": env["build_s"],
        "first_step_s": env["first_step_s"],
        "bare_solver_env_steps_per_s": bare,
        "full_env_steps_per_s": env["env_steps_per_s"],
        "full_over_bare": env["env_steps_per_s"] / bare,
        "bare_random_actions_env_steps_per_s": bare_random,
        "full_over_bare_random_actions": env["env_steps_per_s"] / bare_random,
        "full_standing_env_steps_per_s": env["standing_env_steps_per_s"],
        "full_standing_over_bare": env["standing_env_steps_per_s"] / bare,
        "gpu_mem_mib_per_1000_worlds": env.get("gpu_mem_mib_per_1000_worlds"),
        "non_finite_resets": env["non_finite_resets"],
        "epa_horizon_events": env["epa_horizon_events"],
    }
