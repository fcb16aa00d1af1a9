"""The low-level skill task inside the gate task: a frozen gate policy picks (v_x, w_z) every `decimation` low-level
steps, and the low-level policy learns under those commands in front of SPEC's gates, paying for every step it
touches the frame. It fine-tunes a trained low level for the hierarchy: in its own task the low level never meets a
gate, and the shipped pair's falls are front legs striking the lower bar at the end of the gate policy's approach
(TRAINING.md, session 43). Our extension; the paper trains the low level once, without gates.

The VecEnv contract is LowLevelEnv's (observation groups policy, critic, amp; extras time_outs, amp_terminal, log),
so AMP training runs on it unchanged, except that the critic also sees o_H, refreshed every step: without the gate
it could not foresee the contact penalty (with the low level's 48 inputs alone, the first iteration's value loss was
~1,500, against ~5 for the same checkpoint without gates). A plain low-level checkpoint therefore resumes here with
--fresh-critic. A fall ends the low level's episode (termination), and so does a gate episode that reached its time
limit; the other gate episode ends (passage and run-out, miss, the end of the step in which the robot fell) are
time-outs for it, unless the robot fell in that very step, or the end is a success that pays gate_success_weight,
which terminates (bootstrapped, a success raised its own target: TRAINING.md, session 52).

A share of the worlds may rehearse the plain task instead (plain_share): their gate is parked out of reach and the
low level's own sampler gives their commands (at each reset, omnidirectional), so that the fine-tune does not forget
the commands the gate policy never sends. Without them it does: after 1693 iterations at 4096 worlds the tracking
error in the plain task had tripled and its falls risen to 9 .. 13% (TRAINING.md, session 51)."""

from __future__ import annotations

import torch
import warp as wp

from tensordict import TensorDict

from consjump.envs.gate_env import GateEnv, GateEnvConfig
from consjump.kernels import gate_events as ge
from consjump.scenes import aliengo


class LowUnderGateEnv:
    """rsl_rl VecEnv: one step() is one 50 Hz low-level step; every `decimation`-th step the gate policy acts."""

    num_actions = aliengo.NUM_JOINTS

    def __init__(self, cfg: GateEnvConfig, high_policy, gate_contact_weight: float, gate_success_weight: float = 0.0,
                 plain_share: float = 0.0):
        """high_policy: o_H (N, 38 or 39) -> a_H (N, 2), frozen (consjump.envs.gate_env.load_high_level_policy).
        gate_contact_weight: added to the low level's reward in each step with robot-gate contact (<= 0).
        gate_success_weight: added in the step whose gate episode ends in success (>= 0); when positive, that end
        terminates the low level's episode instead of timing it out (merge_gate_episode_ends says why).
        plain_share: the share of the worlds (the first ones) that run the plain task with their gate parked."""
        if gate_contact_weight > 0:
            raise ValueError(f"gate_contact_weight is a penalty and must be <= 0, got {gate_contact_weight}")
        if gate_success_weight < 0:
            raise ValueError(f"gate_success_weight is a reward and must be >= 0, got {gate_success_weight}")
        if not 0.0 <= plain_share < 1.0:
            raise ValueError(f"plain_share must lie in [0, 1): some worlds must meet the gate, got {plain_share}")
        self.gate = GateEnv(cfg, low_policy=None)
        self.cfg = self.gate.cfg
        self.low = self.gate.low
        self.num_envs, self.device, self.control_dt = self.low.num_envs, self.low.device, self.low.control_dt
        self.max_episode_length = self.gate.max_episode_length * self.cfg.decimation
        self.episode_length_buf = self.low.episode_length_buf
        self.high_policy = high_policy
        self.gate_contact_weight = float(gate_contact_weight)
        self.gate_success_weight = float(gate_success_weight)
        self.contact_steps = wp.zeros(self.num_envs, dtype=float, device=self.gate.wp_device)
        self.contact_steps_t = wp.to_torch(self.contact_steps)
        self.done = wp.zeros(self.num_envs, dtype=float, device=self.gate.wp_device)
        self.time_out = wp.zeros(self.num_envs, dtype=float, device=self.gate.wp_device)
        self.done_t, self.time_out_t = wp.to_torch(self.done), wp.to_torch(self.time_out)
        self.plain_share = float(plain_share)
        plain = torch.arange(self.num_envs, device=self.device) < round(plain_share * self.num_envs)
        if plain.any():
            self.gate.park_gates(plain)
        self._inner = 0
        self._next_command()

    def set_reference_init(self, sample_frames, fraction: float, seed: int = 0) -> None:
        """As LowLevelEnv's: a share of the episodes (gate episodes too) starts from reference frames."""
        self.low.set_reference_init(sample_frames, fraction, seed)

    def get_observations(self) -> TensorDict:
        """The low level's groups, with o_H of this step appended to its critic's."""
        self.gate.observe()
        low = self.low.obs
        critic = torch.cat([low["critic"], self.gate.obs["policy"]], dim=-1)
        return TensorDict({"policy": low["policy"].clone(), "critic": critic, "amp": low["amp"].clone()},
                          batch_size=[self.num_envs], device=self.device)

    def _next_command(self) -> None:
        obs = self.gate.obs["policy"]
        with torch.no_grad():
            actions = self.high_policy(obs)
        if tuple(actions.shape) != (self.num_envs, ge.NUM_ACTIONS):
            raise ValueError(f"the gate policy returns shape {tuple(actions.shape)} for o_H of shape "
                             f"{tuple(obs.shape)}; expected ({self.num_envs}, {ge.NUM_ACTIONS})")
        self.gate.begin_step(actions)
        self.gate.hold_command()

    def step(self, actions: torch.Tensor):
        _, _, _, extras = self.low.step(actions)
        wp.copy(self.done, self.low.done)  # the low level's own ends; a gate reset below clears low.done
        wp.copy(self.time_out, self.low.truncated)
        self.gate.after_low_step(self._inner)
        wp.launch(ge.add_gate_contact_penalty, self.num_envs, [
            self.gate.sim.gate_contact_points, self.low.non_finite, self.gate_contact_weight, self.low.reward,
            self.contact_steps], device=self.gate.wp_device)
        reward, log = self.low.reward_t.clone(), {}
        self._inner += 1
        if self._inner == self.cfg.decimation:
            self._inner = 0
            if self.gate.end_step():
                wp.launch(ge.merge_gate_episode_ends, self.num_envs, [
                    self.gate.done, self.gate.ep_final, self.gate.parked, self.low.terminated,
                    int(self.gate_success_weight > 0.0), self.done, self.time_out],
                    device=self.gate.wp_device)
                wp.launch(ge.add_gate_success_reward, self.num_envs, [
                    self.gate.done, self.gate.ep_final, self.gate_success_weight, wp.from_torch(reward)],
                    device=self.gate.wp_device)
                log = self._episode_log(self.gate.done_t.bool())
            self._next_command()
        else:
            self.gate.hold_command()  # a fall's reset gave that world a random command
        extras = {"time_outs": self.time_out_t.clone(), "amp_terminal": extras["amp_terminal"], "log": log}
        return self.get_observations(), reward, self.done_t.clone(), extras

    def _episode_log(self, ended: torch.Tensor) -> dict[str, torch.Tensor]:
        """One entry per gate episode that ended in a world with a gate: its gate statistics (success, falls,
        collisions, ...) and its steps in contact with the frame (which the penalty charged); and, for the episodes
        without a fall (whose low-level episode began with the gate episode), plain worlds' too, the low level's
        reward terms summed and divided by the episode's length limit, as LowLevelEnv logs them."""
        gated = ended & (self.gate.parked_t == 0)
        if gated.any():
            log = {k: v for k, v in self.gate.episode_log(gated).items() if k.startswith("/gate/")}
            log["/gate/contact_steps"] = self.contact_steps_t[gated].clone()
        else:
            log = {}
        self.contact_steps_t[ended] = 0.0
        whole = ended & (self.gate.ep_final_t[:, ge.FELL] == 0)
        sums = self.low.episode_sums_final_t[whole] / self.cfg.episode.episode_length_s
        log.update({f"/reward/{name}": sums[:, i] for i, name in enumerate(self.low.term_names)})
        return log
