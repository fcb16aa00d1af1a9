"""The high-level gate task as an rsl_rl VecEnv: at 10 Hz the policy picks (v_x_cmd, w_z_cmd); a frozen low-level
actor tracks it for exactly `decimation` (5) low-level steps; events, rewards, episode ends and o_H are Warp kernels
(consjump.kernels.gate_events). Torch is used only at the two policy boundaries."""

from __future__ import annotations

import copy
import math
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import torch
import warp as wp
from tensordict import TensorDict

from consjump.config import LowLevelEnvConfig
from consjump.envs.low_level import LowLevelEnv
from consjump.kernels import gate_events as ge
from consjump.kernels.frames import COORDS_PER_WORLD, DOFS_PER_WORLD
from consjump.kernels.resets import seed_rng
from consjump.policy import LowLevelPolicy, load_policy
from consjump.scenes import aliengo

STAT_NAMES = ge.EP_NAMES[: ge.NUM_STATS]


# -- configuration ----------------------------------------------------------------------------------------------
@dataclass
class ActionLimitConfig:
    """Limits of a_H: the command ranges the low level is trained on (SPEC); the policy is penalised beyond them
    and the low level only ever sees commands clipped to them."""

    v_x: tuple[float, float] = (0.0, 2.4)
    w_z: tuple[float, float] = (-1.57, 1.57)
    # command = policy output + offset (v_x, w_z). Our choice: centred on 1.2 m/s, the initial exploration reaches
    # the bounding speeds (>= 1.4 m/s) that carry the robot through; from 0 the action noise collapsed (std 0.5 ->
    # 0.1 in 200 iterations) while the policy only ever walked.
    offset: tuple[float, float] = (1.2, 0.0)


@dataclass
class GateRewardConfig:
    weights: dict[str, float] = field(default_factory=lambda: dict(ge.REWARD_TERMS))
    # PPO gets scale x the weighted sum (logged terms stay in the table's units). Our choice: with the 1000-point
    # passage and landing terms the returns run to ~2,000, and rsl_rl's value clipping (0.2 per update, absolute)
    # and Adam's step size let the critic follow such returns only over hundreds of iterations; at 0.01 they are
    # legged_gym's size (~10-20). A common factor leaves the optimal policy, and PPO's normalised advantages, as
    # they are. 1.0: SPEC's figures as they stand.
    scale: float = 0.01


@dataclass
class GateEpisodeConfig:
    # The farthest gate centre (6 m ahead, 1.8 m aside: 6.3 m) is 5 s away at a 1.25 m/s pace (SPEC's pacing band:
    # 0.25 .. 1.57 m/s); an approach averaging under 0.9 m/s cannot pass it and finish the post-passage run in time.
    episode_length_s: float = 8.0
    # land and keep running for this long after passage, then end (termination); a success must have cleared the
    # frame (trunk and feet past its far face) by then
    post_passage_s: float = 1.0
    end_on_miss: bool = True  # crossing the gate plane outside the inner square ends the episode (termination)


@dataclass
class GateEnvConfig:
    """The gate task. Gate ranges are low.gate (SPEC); GateEnv forces the low-level settings the hierarchy needs
    (gates on, commands only from the high level, start facing +x, no low-level time-out inside an episode)."""

    low: LowLevelEnvConfig = field(default_factory=LowLevelEnvConfig)
    actions: ActionLimitConfig = field(default_factory=ActionLimitConfig)
    rewards: GateRewardConfig = field(default_factory=GateRewardConfig)
    episode: GateEpisodeConfig = field(default_factory=GateEpisodeConfig)
    decimation: int = 5  # low-level steps per high-level step (10 Hz over 50 Hz)
    # Our extension, off by default (SPEC eq. 8): append the distance to the gate centre to o_H. The paper's text
    # calls the gate's relative position an input, its eq. 8 holds only the direction d_BG, and without the distance
    # the take-off point is a guess (TRAINING.md, session 10). Widen a checkpoint for it with consjump.training.widen.
    gate_distance_obs: bool = False
    record_inner_trace: bool = False  # keep per-low-level-step traces of the last step (evaluation plots)

    def validate(self) -> None:
        if self.decimation <= 0:
            raise ValueError(f"decimation must be positive, got {self.decimation}")
        for name in ("v_x", "w_z"):
            lo, hi = getattr(self.actions, name)
            if lo > hi:
                raise ValueError(f"actions.{name}: lower bound {lo} above upper bound {hi}")
        unknown = set(self.rewards.weights) - set(ge.REWARD_NAMES)
        if unknown:
            raise ValueError(f"rewards.weights: unknown terms {sorted(unknown)}; known: {list(ge.REWARD_NAMES)}")
        if not self.rewards.scale > 0:
            raise ValueError(f"rewards.scale must be positive, got {self.rewards.scale}")
        e = self.episode
        if e.episode_length_s <= 0 or e.post_passage_s < 0:
            raise ValueError(f"episode.episode_length_s must be positive and post_passage_s non-negative, got "
                             f"{e.episode_length_s}, {e.post_passage_s}")
        self.low.validate()

    def force_low_level_settings(self) -> None:
        low = self.low
        low.gate.enabled = True
        low.commands.resample_time = 0.0
        low.init.yaw_range = 0.0
        low.termination.episode_length_s = self.episode.episode_length_s + 1.0


def succeeded(cleared, fell, timeout):
    """1 where an episode succeeded: the base passed through the opening, the whole robot cleared the frame (which
    only a passage can set) and the post-passage run ended without a fall; a pass that the time limit cut short is
    a time-out. 0/1 flags as floats, arrays or tensors."""
    return cleared * (1.0 - fell) * (1.0 - timeout)


def stuck_in_frame(passed, cleared, fell, timeout):
    """1 where a pass's run-out ended with part of the robot still behind the frame's far face and no fall or
    time-out: the front half through, the rear legs caught behind the lower bar. Flags as in succeeded()."""
    return passed * (1.0 - cleared) * (1.0 - fell) * (1.0 - timeout)


# -- policies at the boundary ----------------------------------------------------------------------------------
def load_high_level_policy(path: str | os.PathLike, device: str | torch.device = "cpu",
                           gate_distance_obs: bool = False):
    """A trained gate policy: o_H (N, 38, or 39 with the gate distance) -> (v_x_cmd, w_z_cmd) (N, 2)."""
    return load_policy(path, ge.policy_dim(gate_distance_obs), ge.NUM_ACTIONS, "high-level", device)


def gate_env_config(num_envs: int, device: str, seed: int,
                    policy_checkpoint: str | os.PathLike | None = None) -> GateEnvConfig:
    """The default gate env with num_envs worlds; given the gate policy that will run in it, with that policy's
    interface as its training recorded it (restore_policy_interface)."""
    cfg = GateEnvConfig()
    cfg.low.sim.num_envs, cfg.low.sim.device, cfg.low.sim.seed = num_envs, device, seed
    if policy_checkpoint is not None:
        restore_policy_interface(cfg, policy_checkpoint)
    return cfg


def restore_policy_interface(cfg: GateEnvConfig, checkpoint: str | os.PathLike) -> None:
    """Set what a trained gate policy's inputs and outputs mean from the run config beside it: the gate distance in
    o_H, the action limits and offset that turn its outputs into commands, and the low-level steps per action. An
    env of defaults would otherwise feed the low level other commands than the policy learned to give. Where none
    is recorded (a TorchScript file alone, whose input size then tells) the defaults stay: SPEC's o_H, with a warning,
    since a checkpoint copied away from its run folder would otherwise run under other commands unnoticed (TRAINING.md,
    session 48)."""
    from consjump.training.runs import RUN_CONFIG_NAMES, config_beside

    path, recorded = config_beside(checkpoint)
    if path is None:
        warnings.warn(f"{checkpoint}: no {' or '.join(RUN_CONFIG_NAMES)} beside it, so the gate env takes the default "
                      f"command mapping (action offset {cfg.actions.offset}, v_x {cfg.actions.v_x}, w_z "
                      f"{cfg.actions.w_z}, decimation {cfg.decimation}); copy its run's config.json beside it if it "
                      "was trained with others", stacklevel=2)
    env = recorded.get("env", {})
    cfg.gate_distance_obs = bool(env.get("gate_distance_obs", False))
    if "actions" in env:
        cfg.actions = ActionLimitConfig(**{name: tuple(value) for name, value in env["actions"].items()})
    if "decimation" in env:
        cfg.decimation = int(env["decimation"])


# -- the env ----------------------------------------------------------------------------------------------------
class GateSource(Protocol):
    """Where o_H's gate geometry comes from when it is not the ground truth (e.g. an onboard camera)."""

    def inner_step(self, env: GateEnv) -> None:
        """Called after every low-level step: the source may sense the state now."""

    def observed_gate(self, env: GateEnv) -> wp.array:
        """The gate (N, 6, as sim.gate) the next observation uses; worlds with episode_length 0 just reset."""


class GateEnv:
    """rsl_rl VecEnv: observation groups "policy" (38, o_H; 39 with gate_distance_obs) and "critic" (41; 42);
    actions (v_x_cmd, w_z_cmd)."""

    num_actions = ge.NUM_ACTIONS
    reward_names = ge.REWARD_NAMES
    stat_names = STAT_NAMES

    def __init__(self, cfg: GateEnvConfig, low_policy: LowLevelPolicy | None):
        """low_policy: the frozen low-level actor that step() runs; None where the caller steps the low level
        itself through the step's pieces (consjump.envs.low_under_gate)."""
        cfg = copy.deepcopy(cfg)
        cfg.force_low_level_settings()
        cfg.validate()
        self.cfg = cfg
        self.low = LowLevelEnv(cfg.low)
        self.sim = self.low.sim
        self.num_envs = self.low.num_envs
        self.device = self.low.device
        self.wp_device = self.low.wp_device
        self.low_policy = low_policy
        self.low_dt = self.low.control_dt
        self.dt = cfg.decimation * self.low_dt
        self.max_episode_length = int(round(cfg.episode.episode_length_s / self.dt))
        with wp.ScopedDevice(self.wp_device):
            self._alloc()
        self._views()
        if low_policy is not None:
            self._check_low_policy()
        self._shift_armed = False
        self.inner_trace: dict[str, torch.Tensor] = {}
        self._inner_snapshots: list[dict[str, torch.Tensor]] = []
        self.on_inner_step: Callable[[GateEnv, int], None] | None = None
        """Called after every low-level step with (env, k): recorders read the simulator state at 50 Hz."""
        self.gate_source: GateSource | None = None
        """None: o_H sees the ground-truth gate (sim.gate); else the source's observed gate. Events, rewards and
        episode ends always use the ground truth."""
        self._restart_all(sample=True)

    def _alloc(self) -> None:
        n, f32 = self.num_envs, dict(dtype=float)
        self.rng = wp.zeros(n, dtype=wp.uint32)
        wp.launch(seed_rng, n, [self.cfg.low.sim.seed + 104729, self.rng])
        w = self.cfg.rewards.weights
        self.reward_weights = wp.array([w.get(name, d) for name, d in ge.REWARD_TERMS], **f32)
        self.actions = wp.zeros((n, ge.NUM_ACTIONS), **f32)
        self.last_actions = wp.zeros((n, ge.NUM_ACTIONS), **f32)
        self.held = wp.zeros((n, ge.NUM_ACTIONS), **f32)
        self.limit_excess = wp.zeros(n, **f32)
        self.energy = wp.zeros(n, **f32)
        self.prev_pos = wp.zeros(n, dtype=wp.vec3)
        self.ep = wp.zeros((n, ge.NUM_EP), **f32)
        self.ep_final = wp.zeros((n, ge.NUM_EP), **f32)
        self.terms = wp.zeros((n, ge.NUM_REWARDS), **f32)
        self.reward = wp.zeros(n, **f32)
        self.episode_sums = wp.zeros((n, ge.NUM_REWARDS), **f32)
        self.episode_sums_final = wp.zeros((n, ge.NUM_REWARDS), **f32)
        self.episode_length = wp.zeros(n, dtype=int)
        self.terminated = wp.zeros(n, **f32)
        self.truncated = wp.zeros(n, **f32)
        self.done = wp.zeros(n, **f32)
        self.gate_next = wp.zeros((n, ge.GATE_PARAMS), **f32)
        self.shift_distance = wp.zeros(n, **f32)
        self.shift_y = wp.zeros(n, **f32)
        self.shift_pending = wp.zeros(n, **f32)
        self.shift_mask = wp.zeros(n, **f32)
        self.parked = wp.zeros(n, **f32)
        self.policy_obs = wp.zeros((n, ge.policy_dim(self.cfg.gate_distance_obs)), **f32)
        self.critic_obs = wp.zeros((n, ge.critic_dim(self.cfg.gate_distance_obs)), **f32)

    def _views(self) -> None:
        t = wp.to_torch
        self.actions_t = t(self.actions)
        self.held_t = t(self.held)
        self.reward_t = t(self.reward)
        self.done_t = t(self.done)
        self.terminated_t = t(self.terminated)
        self.truncated_t = t(self.truncated)
        self.terms_t = t(self.terms)
        self.ep_t = t(self.ep)
        self.ep_final_t = t(self.ep_final)
        self.episode_sums_final_t = t(self.episode_sums_final)
        self.episode_length_buf = t(self.episode_length)
        self.gate_t = t(self.sim.gate)
        self.shift_pending_t = t(self.shift_pending)
        self.parked_t = t(self.parked)
        self.obs = TensorDict({"policy": t(self.policy_obs), "critic": t(self.critic_obs)},
                              batch_size=[self.num_envs], device=self.device)

    def _check_low_policy(self) -> None:
        obs = self.low.obs["policy"]
        try:
            with torch.no_grad():
                out = self.low_policy(obs)
        except RuntimeError as e:
            raise ValueError(f"the low-level policy rejects the low-level observation of shape {tuple(obs.shape)}: "
                             f"{str(e).splitlines()[0]}") from e
        if tuple(out.shape) != (self.num_envs, aliengo.NUM_JOINTS):
            raise ValueError(f"the low-level policy returns shape {tuple(out.shape)} for observations of shape "
                             f"{tuple(obs.shape)}; expected ({self.num_envs}, {aliengo.NUM_JOINTS})")

    # -- episode control ----------------------------------------------------------------------------------------
    def _reset_done(self, sample: bool) -> None:
        """New gates (sampled, or gate_next as given) and a fresh robot in the done worlds, then new episodes."""
        g = self.cfg.low.gate
        if sample:
            wp.launch(ge.sample_gates, self.num_envs, [
                self.done, self.parked, self.rng, wp.vec3(g.x[0], g.y[0], g.z[0]), wp.vec3(g.x[1], g.y[1], g.z[1]),
                wp.vec2(*g.l_out), wp.vec2(*g.bar_width), wp.vec2(*g.thickness), self.gate_next])
        self.sim.set_gates(self.done, self.gate_next)
        self.low.reset_worlds(self.done_t.bool())
        wp.launch(ge.reset_episodes, self.num_envs, [
            self.done, self.sim.state_0.joint_q, math.nan, self.ep, self.ep_final, self.episode_sums,
            self.episode_sums_final, self.episode_length, self.last_actions, self.prev_pos, self.shift_pending])

    def _restart_all(self, sample: bool) -> None:
        """Every world starts a new episode (gates sampled, or gate_next as given); o_H of the new state."""
        with wp.ScopedDevice(self.wp_device):
            self.done.fill_(1.0)
            self._reset_done(sample)
            self.done.zero_()
            self.observe()

    def observe(self) -> None:
        """o_H and the critic's observation of the current state (end_step calls it; so may a caller in between)."""
        s = self.sim
        gate = s.gate if self.gate_source is None else self.gate_source.observed_gate(self)
        wp.launch(ge.high_level_observations, self.num_envs, [
            s.state_0.joint_q, s.state_0.joint_qd, s.nominal_q, gate, self.last_actions,
            int(self.cfg.gate_distance_obs), self.policy_obs, self.critic_obs])

    def reset_with_gates(self, gates: torch.Tensor) -> TensorDict:
        """Restart every world with the given gates (N, 6: centre x, y, z, l_out, l_in, thickness), e.g. for seeded
        evaluation suites. Statistics of unfinished episodes are dropped."""
        if tuple(gates.shape) != (self.num_envs, ge.GATE_PARAMS):
            raise ValueError(f"gates must have shape ({self.num_envs}, {ge.GATE_PARAMS}), got {tuple(gates.shape)}")
        g = gates.detach().to(self.device, torch.float32)
        bad = (~((g[:, 4] > 0) & (g[:, 4] < g[:, 3]) & (g[:, 5] > 0))).nonzero()
        if len(bad):
            i = int(bad[0])
            raise ValueError(f"every gate needs 0 < l_in < l_out and a positive thickness; gate {i} has l_out "
                             f"{float(g[i, 3]):g}, l_in {float(g[i, 4]):g}, thickness {float(g[i, 5]):g}")
        wp.to_torch(self.gate_next).copy_(g)
        self._restart_all(sample=False)
        self._shift_armed = False
        return self.get_observations()

    def park_gates(self, worlds: torch.Tensor) -> None:
        """Park the gates of the given worlds (bool, N) out of reach, 1000 m ahead, from now on, and leave their
        command to the low level's own sampler: LowUnderGateEnv's plain worlds, where the low level rehearses its own
        task. Restarts every world; reset_with_gates still places the gates it is given."""
        if tuple(worlds.shape) != (self.num_envs,):
            raise ValueError(f"worlds must have shape ({self.num_envs},), got {tuple(worlds.shape)}")
        self.parked_t.copy_(worlds.to(self.device, torch.float32))
        self._restart_all(sample=True)

    def set_gate_shift(self, trigger_distance: torch.Tensor, shift_y: torch.Tensor) -> None:
        """Moving gates: in worlds with shift_y != 0 the gate moves shift_y sideways once the base is within
        trigger_distance (m, along x) of it; checked once per high-level step, cleared when the episode ends."""
        for name, x in (("trigger_distance", trigger_distance), ("shift_y", shift_y)):
            if tuple(x.shape) != (self.num_envs,):
                raise ValueError(f"{name} must have shape ({self.num_envs},), got {tuple(x.shape)}")
        wp.to_torch(self.shift_distance).copy_(trigger_distance)
        wp.to_torch(self.shift_y).copy_(shift_y)
        self.shift_pending_t.copy_((shift_y != 0).to(torch.float32))
        self._shift_armed = bool(self.shift_pending_t.any())

    def _shift_gates(self) -> None:
        wp.launch(ge.trigger_gate_shift, self.num_envs, [
            self.sim.state_0.joint_q, self.sim.gate, self.shift_distance, self.shift_y, self.shift_pending,
            self.gate_next, self.shift_mask])
        if bool(wp.to_torch(self.shift_mask).any()):
            self.sim.set_gates(self.shift_mask, self.gate_next)
        self._shift_armed = bool(self.shift_pending_t.any())

    # -- rsl_rl VecEnv ------------------------------------------------------------------------------------------
    def get_observations(self) -> TensorDict:
        return self.obs.clone()

    def step(self, actions: torch.Tensor):
        if self.low_policy is None:
            raise RuntimeError("this GateEnv has no low-level policy: its owner steps the low level (begin_step, "
                               "hold_command, low.step, after_low_step, end_step)")
        with wp.ScopedDevice(self.wp_device):
            self.begin_step(actions)
            for k in range(self.cfg.decimation):
                self.hold_command()
                with torch.no_grad():
                    low_actions = self.low_policy(self.low.obs["policy"])
                self.low.step(low_actions)
                self.after_low_step(k)
            any_done = self.end_step()
        extras = {"time_outs": self.truncated_t.clone(), "stats": self.ep_final_t[:, : ge.NUM_STATS].clone(),
                  "log": self.episode_log(self.done_t.bool()) if any_done else {}}
        return self.get_observations(), self.reward_t.clone(), self.done_t.clone(), extras

    # -- the step in pieces: step() runs them with the frozen low level; LowUnderGateEnv with a learning one ------
    def begin_step(self, actions: torch.Tensor) -> None:
        """Take a_H (N, 2): clip it to the command that the next `decimation` low-level steps hold."""
        if actions.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.num_actions}), got "
                             f"{tuple(actions.shape)}")
        self.actions_t.copy_(actions)
        self._inner_snapshots = []
        a = self.cfg.actions
        wp.launch(ge.begin_step, self.num_envs, [
            self.actions, wp.vec2(*a.offset), wp.vec2(a.v_x[0], a.w_z[0]), wp.vec2(a.v_x[1], a.w_z[1]), self.held,
            self.limit_excess, self.energy], device=self.wp_device)

    def hold_command(self) -> None:
        """Put the held command into the low level's command and its observations (a low-level reset, e.g. after a
        fall, samples its own)."""
        wp.launch(ge.hold_command, self.num_envs, [self.held, self.parked, self.low.commands, self.low.policy_obs,
                                                   self.low.critic_obs], device=self.wp_device)

    def after_low_step(self, k: int) -> None:
        """Events of low-level step k of this high-level step (passage, contacts, energy, flight, falls)."""
        s, e = self.sim, self.cfg.episode
        wp.launch(ge.inner_step_events, self.num_envs, [
            s.state_0.joint_q, s.state_0.joint_qd, s.torques, self.low.terminated, s.gate_contact_points,
            s.all_feet_air, s.foot_pos_world, aliengo.FOOT_RADIUS, aliengo.TRUNK_HALF_LENGTH, s.gate, self.low_dt,
            e.post_passage_s, int(e.end_on_miss), self.prev_pos, self.energy, self.ep], device=self.wp_device)
        if self.gate_source is not None:
            self.gate_source.inner_step(self)
        if self.cfg.record_inner_trace:
            self._inner_snapshots.append(self._snapshot())
        if self.on_inner_step is not None:
            self.on_inner_step(self, k)

    def end_step(self) -> bool:
        """Rewards and episode ends of the high-level step; new gates and robots where episodes ended; o_H. Returns
        whether any episode ended."""
        s = self.sim
        with wp.ScopedDevice(self.wp_device):
            wp.launch(ge.end_step, self.num_envs, [
                s.state_0.joint_q, s.state_0.joint_qd, s.gate, self.actions, self.energy, self.limit_excess,
                self.reward_weights, self.cfg.rewards.scale, self.max_episode_length, self.episode_length, self.ep,
                self.last_actions, self.terms, self.reward, self.episode_sums, self.terminated, self.truncated,
                self.done])
            if self._shift_armed:
                self._shift_gates()
            any_done = bool(self.done_t.any())
            if any_done:
                self._reset_done(sample=True)
            self.observe()
        if self._inner_snapshots:
            snaps = self._inner_snapshots
            self.inner_trace = {k: torch.stack([snap[k] for snap in snaps]) for k in snaps[0]}
        return any_done

    def episode_log(self, done: torch.Tensor) -> dict[str, torch.Tensor]:
        """Values of the episodes that ended this step (one entry per episode, so rsl_rl's mean over the
        iteration is a mean over episodes): reward-term sums divided by the maximum episode duration, as the
        low level logs them, and the gate statistics."""
        sums = self.episode_sums_final_t[done] / self.cfg.episode.episode_length_s
        log = {f"/reward/{name}": sums[:, i] for i, name in enumerate(self.reward_names)}
        fin = self.ep_final_t[done]
        col = {name: fin[:, i] for i, name in enumerate(STAT_NAMES)}
        log["/gate/success"] = succeeded(col["cleared"], col["fell"], col["timeout"])
        for name in ("passed", "cleared", "missed", "fell", "timeout", "collisions", "contact_time", "airborne_time",
                     "peak_speed"):
            log[f"/gate/{name}"] = col[name]
        return log

    # -- traces for evaluation ----------------------------------------------------------------------------------
    def _snapshot(self) -> dict[str, torch.Tensor]:
        q = wp.to_torch(self.sim.state_0.joint_q).view(self.num_envs, COORDS_PER_WORLD)
        qd = wp.to_torch(self.sim.state_0.joint_qd).view(self.num_envs, DOFS_PER_WORLD)
        return {"base_pos": q[:, :3].clone(), "base_quat": q[:, 3:7].clone(), "base_vel": qd[:, :3].clone(),
                "joint_q": q[:, 7:].clone(), "torques": wp.to_torch(self.sim.torques).clone(),
                "foot_contact": wp.to_torch(self.sim.foot_contact).clone(),
                "all_feet_air": wp.to_torch(self.sim.all_feet_air).clone(), "command": self.held_t.clone(),
                "gate": self.gate_t.clone(), "ended": self.ep_t[:, ge.ENDED].clone()}

    def trace(self) -> dict[str, torch.Tensor]:
        """The state after the last high-level step (clones): base pose and velocity, joints, torques, feet,
        held command, raw action, gate, and the running episode statistics."""
        snap = self._snapshot()
        snap["action"] = self.actions_t.clone()
        snap["episode"] = self.ep_t[:, : ge.NUM_STATS].clone()
        return snap
