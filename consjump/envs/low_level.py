"""The low-level skill task as an rsl_rl VecEnv: velocity-command tracking with SPEC's rewards, observation
groups `policy` (45), `critic` (48) and `amp` (43), and resets inside the captured step graph."""

from __future__ import annotations

import contextlib

import torch
import warp as wp
from tensordict import TensorDict

from consjump import amp_state as amp_layout
from consjump.config import LowLevelEnvConfig
from consjump.envs.reference_init import frames_to_states
from consjump.envs.sim import Simulation
from consjump.kernels import observations, resets, rewards, terminations
from consjump.scenes import aliengo


class LowLevelEnv:
    """rsl_rl VecEnv over `Simulation`. One `step()` is one 50 Hz control step for every world."""

    num_actions = aliengo.NUM_JOINTS

    def __init__(self, cfg: LowLevelEnvConfig | None = None):
        self.cfg = cfg = cfg or LowLevelEnvConfig()
        cfg.validate()
        self.sim = Simulation(cfg.sim, cfg.actuator, cfg.randomization, with_gate=cfg.gate.enabled,
                              contact_force_threshold=cfg.termination.fall_contact_force)
        self.num_envs = cfg.sim.num_envs
        self.wp_device = self.sim.device
        self.device = wp.device_to_torch(self.wp_device)
        self.control_dt = cfg.sim.control_dt
        self.max_episode_length = int(round(cfg.termination.episode_length_s / self.control_dt))
        self.term_names = rewards.TERM_NAMES
        with wp.ScopedDevice(self.wp_device):
            self._alloc()
        self._views()
        self._graph = None
        self._reference_sampler = None
        self._steps_since_check = 0
        self.overflow_check_interval = 1 if self.wp_device.is_cpu else 50
        with wp.ScopedDevice(self.wp_device):
            self._initial_reset()
            if cfg.sim.use_graph:
                self._capture()

    # -- buffers ------------------------------------------------------------------------------------------------
    def _alloc(self) -> None:
        n, f32 = self.num_envs, dict(dtype=float)
        rc = self.cfg.rewards
        self.reward_weights = wp.array([rc.weights.get(name, w) for name, _, w in rewards.TERMS], **f32)
        self.reward_groups = wp.array([g for _, g, _ in rewards.TERMS], dtype=int)
        self.rng = wp.zeros(n, dtype=wp.uint32)
        wp.launch(resets.seed_rng, n, [self.cfg.sim.seed, self.rng])
        self.commands = wp.zeros((n, 3), **f32)
        self.last_actions = wp.zeros((n, 12), **f32)
        self.joint_qd_prev = wp.zeros((n, 12), **f32)
        self.flight_timer = wp.zeros(n, **f32)  # s the current all-feet-airborne phase has lasted
        self.terms = wp.zeros((n, rewards.NUM_TERMS), **f32)
        self.reward = wp.zeros(n, **f32)
        self.episode_sums = wp.zeros((n, rewards.NUM_TERMS), **f32)
        self.episode_sums_final = wp.zeros((n, rewards.NUM_TERMS), **f32)
        self.episode_length = wp.zeros(n, dtype=int)
        self.terminated = wp.zeros(n, **f32)
        self.truncated = wp.zeros(n, **f32)
        self.done = wp.zeros(n, **f32)
        self.non_finite = wp.zeros(n, dtype=int)
        self.non_finite_count = wp.zeros(1, dtype=int)
        self.init_q = wp.zeros((n, 19), **f32)
        self.init_qd = wp.zeros((n, 18), **f32)
        self.policy_obs = wp.zeros((n, observations.POLICY_DIM), **f32)
        self.critic_obs = wp.zeros((n, observations.CRITIC_DIM), **f32)
        self.amp_obs = wp.zeros((n, amp_layout.DIM), **f32)
        self.amp_terminal = wp.zeros((n, amp_layout.DIM), **f32)

    def _views(self) -> None:
        t = wp.to_torch
        self.actions_t = t(self.sim.actions)
        self.commands_t = t(self.commands)
        self.reward_t = t(self.reward)
        self.done_t = t(self.done)
        self.truncated_t = t(self.truncated)
        self.terminated_t = t(self.terminated)
        self.episode_length_buf = t(self.episode_length)
        self.episode_sums_final_t = t(self.episode_sums_final)
        self.terms_t = t(self.terms)
        self.init_q_t = t(self.init_q)
        self.init_qd_t = t(self.init_qd)
        self.obs = TensorDict(
            {"policy": t(self.policy_obs), "critic": t(self.critic_obs), "amp": t(self.amp_obs)},
            batch_size=[self.num_envs], device=self.device)
        self.amp_terminal_t = t(self.amp_terminal)

    # -- the step, in pieces that are captured together ---------------------------------------------------------
    def _sample_next_init(self) -> None:
        ic = self.cfg.init
        wp.launch(resets.sample_nominal_init, self.num_envs, [
            self.rng, self.sim.nominal_q, ic.base_height, ic.joint_noise, ic.yaw_range, self.init_q, self.init_qd])

    def _reset_done(self) -> None:
        r = self.cfg.randomization
        d_lo = int(round(r.latency[0] / self.sim.physics_dt))
        d_hi = int(round(r.latency[1] / self.sim.physics_dt))
        s = self.sim
        wp.launch(resets.reset_done_worlds, self.num_envs, [
            self.done, self.init_q, self.init_qd, self.rng, *r.motor_strength, *r.motor_offset, d_lo, d_hi,
            s.state_0.joint_q, s.state_0.joint_qd, s.motor_strength, s.motor_offset, s.delay_substeps,
            s.target_prev, s.target_new, self.last_actions, self.joint_qd_prev, self.flight_timer,
            self.episode_length, self.episode_sums, self.episode_sums_final, s.reset_mask])
        c = self.cfg.commands
        resample = int(round(c.resample_time / self.control_dt)) if c.resample_time > 0 else 0
        wp.launch(resets.resample_commands, self.num_envs, [
            self.done, self.episode_length, resample, self.rng, wp.vec3(c.v_x[0], c.v_y[0], c.w_z[0]),
            wp.vec3(c.v_x[1], c.v_y[1], c.w_z[1]), c.in_place_share, self.commands])
        s.refresh_reset_worlds()

    def _observe(self) -> None:
        s = self.sim
        wp.launch(observations.low_level_observations, self.num_envs, [
            s.state_0.joint_q, s.state_0.joint_qd, s.nominal_q, self.last_actions, self.commands, self.policy_obs,
            self.critic_obs])
        wp.launch(observations.amp_state, self.num_envs, [
            s.state_0.joint_q, s.state_0.joint_qd, s.foot_pos_base, self.amp_obs])

    def _step_body(self) -> None:
        s, n = self.sim, self.num_envs
        rc, tc = self.cfg.rewards, self.cfg.termination
        s.latch_actions()
        s.physics_step()
        wp.launch(rewards.low_level_rewards, n, [
            s.state_0.joint_q, s.state_0.joint_qd, self.joint_qd_prev, self.commands, s.foot_height, s.foot_contact,
            s.all_feet_air, s.torques, s.actions, self.last_actions, self.control_dt, rc.tracking_sharpness,
            *map(float, rc.air_command_ramp), int(rc.air_gated_by_tracking), float(rc.flight_height_floor),
            float(rc.flight_time_floor), self.flight_timer, self.reward_weights, self.reward_groups, rc.task_ratio,
            rc.reg_ratio, self.terms, self.reward, self.episode_sums])
        wp.launch(terminations.low_level_terminations, n, [
            s.state_0.joint_q, s.state_0.joint_qd, s.fall_contact, tc.max_tilt, self.max_episode_length,
            self.episode_length, self.terminated, self.truncated, self.done, self.non_finite,
            self.non_finite_count])
        wp.launch(terminations.zero_non_finite_rewards, n, [self.non_finite, self.reward, self.terms,
                                                            self.episode_sums])
        wp.launch(observations.amp_state, n, [s.state_0.joint_q, s.state_0.joint_qd, s.foot_pos_base,
                                              self.amp_terminal])
        wp.launch(resets.end_of_step_bookkeeping, (n, 12), [
            s.state_0.joint_qd, s.actions, self.last_actions, self.joint_qd_prev])
        self._reset_done()
        self._observe()
        self._sample_next_init()

    def _initial_reset(self) -> None:
        self._sample_next_init()
        self.done.fill_(1.0)
        self._reset_done()
        self.done.zero_()
        self._observe()
        self._sample_next_init()

    def _capture(self) -> None:
        """Warm up once (allocates solver scratch, compiles), restore the state, then capture the whole step."""
        s = self.sim
        saved = [wp.clone(a) for a in self._mutable_arrays()]
        self._step_body()
        for a, b in zip(self._mutable_arrays(), saved):
            wp.copy(a, b)
        with wp.ScopedCapture(device=self.wp_device) as cap:
            self._step_body()
        self._graph = cap.graph
        s.overflow.zero_()

    def _mutable_arrays(self):
        s = self.sim
        return [s.state_0.joint_q, s.state_0.joint_qd, s.state_0.body_q, s.state_0.body_qd, s.target_prev,
                s.target_new, s.motor_strength, s.motor_offset, s.delay_substeps, self.rng, self.commands,
                self.last_actions, self.joint_qd_prev, self.flight_timer, self.episode_sums, self.episode_length,
                self.init_q, self.init_qd, self.policy_obs, self.critic_obs, self.amp_obs, self.non_finite_count]

    @contextlib.contextmanager
    def _ordered_after_torch(self):
        """Run Warp work after the torch work queued so far, and torch work after it: on CUDA, Warp and torch
        use different streams, and the buffers behind the zero-copy views are shared."""
        with wp.ScopedDevice(self.wp_device):
            if not self.wp_device.is_cuda:
                yield
                return
            torch_stream = wp.stream_from_torch(torch.cuda.current_stream(self.device))
            warp_stream = wp.get_stream(self.wp_device)
            warp_stream.wait_stream(torch_stream)
            yield
            torch_stream.wait_stream(warp_stream)

    # -- rsl_rl VecEnv ------------------------------------------------------------------------------------------
    def get_observations(self) -> TensorDict:
        """A copy: rsl_rl keeps observations across steps, and the buffers behind self.obs change in place."""
        return self.obs.clone()

    def step(self, actions: torch.Tensor):
        if actions.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.num_actions}), got "
                             f"{tuple(actions.shape)}")
        self.actions_t.copy_(actions)
        with self._ordered_after_torch():
            if self._graph is not None:
                wp.capture_launch(self._graph)
            else:
                self._step_body()
        if self._reference_sampler is not None:
            self._refresh_reference_init()
        self._steps_since_check += 1
        if self._steps_since_check >= self.overflow_check_interval:
            self._steps_since_check = 0
            self.sim.check_overflow()
        extras = {"time_outs": self.truncated_t.clone(), "amp_terminal": self.amp_terminal_t.clone(),
                  "log": self._episode_log()}
        return self.obs.clone(), self.reward_t.clone(), self.done_t.clone(), extras

    def _episode_log(self) -> dict[str, torch.Tensor]:
        """One value per episode that ended in this step (rsl_rl averages the concatenation, so this is a mean
        over episodes): per-term sums divided by the maximum episode duration (legged_gym's convention), and
        whether the episode ended in a fall or a time-out. Empty when no episode ended."""
        ended = self.done_t.nonzero().squeeze(-1)
        if ended.numel() == 0:
            return {}
        per_term = self.episode_sums_final_t[ended] / self.cfg.termination.episode_length_s
        log = {f"/reward/{name}": per_term[:, i] for i, name in enumerate(self.term_names)}
        log["/termination/fall"] = self.terminated_t[ended]
        log["/termination/timeout"] = self.truncated_t[ended]
        return log

    # -- helpers for users and tasks ----------------------------------------------------------------------------
    def set_reference_init(self, sample_frames, fraction: float, seed: int = 0) -> None:
        """Start a share `fraction` of episodes from reference frames: sample_frames(n) -> dict of motion frames
        (consjump.motions.MotionLibrary.sample_frames). Refreshed after every step, outside the graph."""
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"reference-init fraction must be in [0, 1], got {fraction}")
        self._reference_sampler = sample_frames
        self._reference_fraction = fraction
        self._reference_gen = torch.Generator(device=self.device).manual_seed(seed)
        self._refresh_reference_init()

    def _refresh_reference_init(self) -> None:
        n, gen = self.num_envs, self._reference_gen
        q, qd = frames_to_states(self._reference_sampler(n, gen),
                                 (torch.rand(n, device=self.device, generator=gen) * 2 - 1) * self.cfg.init.yaw_range)
        use = torch.rand(n, device=self.device, generator=gen) < self._reference_fraction
        self.init_q_t[use] = q[use]
        self.init_qd_t[use] = qd[use]

    @property
    def non_finite_resets(self) -> int:
        """Worlds reset because their state became NaN/inf since construction."""
        return int(self.non_finite_count.numpy()[0])

    def reset_worlds(self, mask: torch.Tensor) -> None:
        """Reset the worlds where mask is True (outside the step), e.g. for evaluation."""
        self.done_t.copy_(mask.to(self.done_t.dtype))
        with self._ordered_after_torch():
            self._reset_done()
            self._observe()
            self._sample_next_init()
        self.done_t.zero_()
