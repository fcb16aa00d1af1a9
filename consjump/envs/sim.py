"""The batched physics core: one Newton model of N worlds stepped by SolverMuJoCo at 50 Hz with 4 substeps,
the actuator (analytic PD or an actuator network) applied every substep, and per-world contact bookkeeping. Tasks
build on it."""

from __future__ import annotations

import mujoco_warp
import numpy as np
import warp as wp

import newton
from consjump.actuator_net import load_actuator_net
from consjump.config import ActuatorConfig, RandomizationConfig, SimConfig
from consjump.kernels import actuator, contacts
from consjump.kernels.feet import foot_kinematics
from consjump.kernels.gate import GATE_PARAMS, NUM_BARS, place_gate_bars
from consjump.scenes import aliengo
from consjump.scenes.builder import build_scene


def resolve_device(name: str) -> wp.context.Device:
    try:
        return wp.get_device(name)
    except (RuntimeError, ValueError) as e:
        known = ", ".join(str(d) for d in wp.get_devices())
        raise ValueError(f"unknown device {name!r} (available: {known})") from e


def quiet_warp() -> None:
    """Silence Warp's report of every kernel module it loads, which buries a script's own output."""
    wp.config.quiet = True
    wp.config.log_level = wp.LOG_WARNING


@wp.kernel
def _or_overflow(overflow: wp.array(dtype=wp.int32), acc: wp.array(dtype=wp.int32)):
    w = wp.tid()
    acc[w] = acc[w] | overflow[w]


class Simulation:
    """Owns model, states, control and solver; `physics_step()` is graph-capturable (no host reads)."""

    def __init__(self, sim: SimConfig, act: ActuatorConfig, rand: RandomizationConfig, with_gate: bool = False,
                 contact_force_threshold: float = 1.0):
        """contact_force_threshold: N above which a non-foot part counts as touching the ground."""
        self.cfg = sim
        self.contact_force_threshold = contact_force_threshold
        self.device = resolve_device(sim.device)
        self.num_envs = sim.num_envs
        self.substeps = sim.substeps
        self.physics_dt = sim.control_dt / sim.substeps
        self.act_cfg = act
        self.with_gate = with_gate
        with wp.ScopedDevice(self.device):
            self.model, self.layout = build_scene(
                sim.num_envs, robot_file=sim.robot_file, with_gate=with_gate, contact_gap=sim.contact_gap,
                device=self.device,
            )
            self._randomize_trunk_mass(rand.added_mass, sim.seed)
            self.actuator_net = (load_actuator_net(act.net_file, act.net_activation, self.device)
                                 if act.model == "net" else None)
            self.solver = newton.solvers.SolverMuJoCo(
                self.model, solver="newton", integrator="implicitfast", cone="pyramidal", impratio=1.0,
                njmax=sim.njmax, nconmax=sim.nconmax,
            )
            self.state_0 = self.model.state()
            self.state_1 = self.model.state()
            self.control = self.model.control()
            newton.eval_fk(self.model, self.model.joint_q, self.model.joint_qd, self.state_0)
            pipe = newton.CollisionPipeline(
                self.model, rigid_contact_max=self.solver.get_max_contact_count(), soft_contact_max=0
            )
            self.contacts = pipe.contacts()
            kinds = self.solver.ObservableKind
            self.obs_inner = self.solver.observables(kinds={kinds.OVERFLOW})
            self.obs_last = self.solver.observables(contacts=self.contacts, kinds={kinds.CONTACT_F, kinds.OVERFLOW})
            self._alloc()

    def _randomize_trunk_mass(self, added_mass: tuple[float, float], seed: int) -> None:
        """Per-world payload on the trunk, drawn once (as legged_gym does at env creation)."""
        rng = np.random.default_rng(seed + 7919)
        mass = self.model.body_mass.numpy()
        trunk = np.arange(self.num_envs) * self.layout.bodies_per_world
        mass[trunk] += rng.uniform(*added_mass, size=self.num_envs).astype(np.float32)
        self.model.body_mass.assign(mass)
        inv = self.model.body_inv_mass.numpy()
        inv[trunk] = 1.0 / mass[trunk]
        self.model.body_inv_mass.assign(inv)
        self.trunk_mass = mass[trunk].copy()

    def _alloc(self) -> None:
        n = self.num_envs
        f32 = dict(dtype=float)
        self.nominal_q = wp.array(aliengo.NOMINAL_Q.astype(np.float32), **f32)
        no_load_speeds = aliengo.no_load_speeds(self.act_cfg.no_load_speed_scale)
        self.motor_limits = wp.array(np.stack([aliengo.TORQUE_LIMITS, no_load_speeds], 1).astype(np.float32),
                                     dtype=wp.vec2)
        self.foot_body_local = wp.array(self.layout.foot_body_local, dtype=int)
        self.shape_kind = wp.array(self.layout.shape_kind, dtype=int)
        self.shape_foot = wp.array(self.layout.shape_foot, dtype=int)
        self.actions = wp.zeros((n, 12), **f32)
        self.target_prev = wp.zeros((n, 12), **f32)
        self.target_new = wp.zeros((n, 12), **f32)
        self.motor_strength = wp.ones((n, 12), **f32)
        self.motor_offset = wp.zeros((n, 12), **f32)
        self.delay_substeps = wp.zeros(n, dtype=int)
        self.torques = wp.zeros((n, 12), **f32)
        if self.actuator_net is not None:
            self.err_hist = wp.zeros((n, 12), dtype=wp.vec3)  # position errors at substeps t, t-1, t-2
            self.vel_hist = wp.zeros((n, 12), dtype=wp.vec3)  # joint velocities at substeps t, t-1, t-2
        self.foot_force = wp.zeros((n, 4), dtype=wp.vec3)
        self.foot_force_norm = wp.zeros((n, 4), **f32)
        self.foot_contact = wp.zeros((n, 4), **f32)
        self.all_feet_air = wp.zeros(n, **f32)
        self.body_ground_contact = wp.zeros(n, dtype=int)
        self.fall_contact = wp.zeros(n, dtype=int)
        self.gate_contact_points = wp.zeros(n, dtype=int)
        self.foot_pos_world = wp.zeros((n, 4), dtype=wp.vec3)
        self.foot_pos_base = wp.zeros((n, 4), dtype=wp.vec3)
        self.foot_height = wp.zeros((n, 4), **f32)
        self.overflow = wp.zeros(n, dtype=wp.int32)
        self.epa_horizon_events = 0  # see check_overflow
        self.reset_mask = wp.zeros(n + 1, dtype=wp.bool)  # last entry: the shared world -1, never reset
        self.gate = wp.zeros((n, GATE_PARAMS), **f32)
        self.gate_shape_start = wp.array(self.layout.gate_shape_start, dtype=int)
        ctrl = self.control.joint_f
        ctrl.zero_()
        self.target_prev.assign(np.tile(aliengo.NOMINAL_Q, (n, 1)).astype(np.float32))
        self.target_new.assign(self.target_prev)

    # -- graph-capturable pieces ---------------------------------------------------------------------------------
    def latch_actions(self) -> None:
        wp.launch(actuator.latch_targets, (self.num_envs, 12),
                  [self.actions, self.nominal_q, self.act_cfg.action_scale, self.target_prev, self.target_new])

    def physics_step(self) -> None:
        """Actuator + solver for every substep, then contact bookkeeping and foot kinematics."""
        for k in range(self.substeps):
            self._apply_actuator(k)
            last = k == self.substeps - 1
            obs = self.obs_last if last else self.obs_inner
            self.solver.step(self.state_0, self.state_1, self.control, self.contacts, self.physics_dt,
                             observables=obs)
            wp.launch(_or_overflow, self.num_envs, [obs.overflow, self.overflow])
            if last and self.substeps % 2 == 1:
                self.state_0.assign(self.state_1)
            else:
                self.state_0, self.state_1 = self.state_1, self.state_0
        self.update_contacts()
        self.update_feet()

    def _apply_actuator(self, k: int) -> None:
        """Torques of substep k into joint_f, from the analytic PD or the actuator network."""
        s0, net = self.state_0, self.actuator_net
        if net is None:
            wp.launch(actuator.pd_torques, (self.num_envs, 12), [
                s0.joint_q, s0.joint_qd, self.target_prev, self.target_new, self.delay_substeps,
                k, self.act_cfg.kp, self.act_cfg.kd, self.motor_strength, self.motor_offset, self.motor_limits,
                self.torques, self.control.joint_f])
            return
        wp.launch(actuator.net_torques, (self.num_envs, 12), [
            s0.joint_q, s0.joint_qd, self.target_prev, self.target_new, self.delay_substeps, k, net.weights,
            net.biases, net.layer_sizes, net.weight_offsets, net.bias_offsets, net.num_layers, net.activation,
            self.err_hist, self.vel_hist, self.motor_strength, self.motor_offset, self.motor_limits, self.torques,
            self.control.joint_f])

    def update_contacts(self) -> None:
        wp.launch(contacts.clear_contacts, self.num_envs,
                  [self.foot_force, self.body_ground_contact, self.fall_contact, self.gate_contact_points])
        wp.launch(contacts.accumulate_contacts, self.contacts.rigid_contact_max, [
            self.contacts.rigid_contact_count, self.contacts.rigid_contact_shape0, self.contacts.rigid_contact_shape1,
            self.obs_last.contact_f, self.shape_kind, self.shape_foot, self.model.shape_world,
            self.contact_force_threshold, self.foot_force, self.body_ground_contact, self.fall_contact,
            self.gate_contact_points])
        wp.launch(contacts.foot_contact_state, self.num_envs, [
            self.foot_force, self.body_ground_contact, contacts.AIR_FORCE_THRESHOLD, self.foot_force_norm,
            self.foot_contact, self.all_feet_air])

    def update_feet(self) -> None:
        wp.launch(foot_kinematics, (self.num_envs, 4), [
            self.state_0.joint_q, self.state_0.body_q, self.foot_body_local, self.layout.bodies_per_world,
            aliengo.FOOT_RADIUS, self.foot_pos_world, self.foot_pos_base, self.foot_height])

    def refresh_reset_worlds(self) -> None:
        """After joint_q/qd of the worlds in reset_mask were rewritten: body poses, MuJoCo warm starts and the
        actuator network's history."""
        newton.eval_fk(self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0,
                       mask=self.reset_mask[: self.num_envs])
        self.solver.reset(self.state_0, world_mask=self.reset_mask, flags=0)
        if self.actuator_net is not None:
            wp.launch(actuator.clear_net_history, (self.num_envs, 12), [self.reset_mask, self.err_hist, self.vel_hist])
        self.update_feet()

    # -- host-side checks and model edits -----------------------------------------------------------------------
    def check_overflow(self) -> None:
        """Fail loudly when a world dropped contacts or constraint rows since the last check. An EPA horizon
        overflow is not a capacity: MuJoCo Warp's EPA (penetration depth of a convex pair, e.g. a capsule in a gate
        bar) gave up on a degenerate polytope and skipped that one pair for that substep, with a fixed buffer no
        setting raises; it is counted in `epa_horizon_events` (worlds x checks) and the run goes on."""
        bits = self.overflow.numpy()
        if not bits.any():
            return
        epa = int(mujoco_warp.OverflowType.EPA_HORIZON)
        self.epa_horizon_events += int(np.count_nonzero(bits & epa))
        fatal = bits & ~epa
        self.overflow.zero_()
        if fatal.any():
            worlds = np.nonzero(fatal)[0]
            flags = [*mujoco_warp.OverflowType, *newton.solvers.SolverMuJoCo.OverflowBits]
            names = [f.name for f in flags if int(fatal[worlds[0]]) & int(f)]
            data = self.solver.mjw_data
            raise RuntimeError(
                f"contact/constraint capacity overflow in {len(worlds)} world(s) (first: {worlds[:8].tolist()}, "
                f"bits {int(fatal[worlds[0]]):#x} {names}); raise sim.nconmax (now {self.cfg.nconmax}, "
                f"{data.naconmax // data.nworld} per world after MuJoCo Warp's rounding) or sim.njmax "
                f"(now {self.cfg.njmax})")

    def set_gates(self, world_mask: wp.array, gate_params: wp.array) -> None:
        """Move and resize the gate frames of the worlds where world_mask (float, N) is non-zero to gate_params
        (N, 6); not capturable, because the solver reloads shape properties."""
        if not self.with_gate:
            raise RuntimeError("this simulation was built without gates (gate.enabled = False)")
        wp.launch(place_gate_bars, (self.num_envs, NUM_BARS), [
            gate_params, world_mask, self.gate_shape_start, self.gate, self.model.shape_transform,
            self.model.shape_scale],
            device=self.device)
        self.solver.notify_model_changed(newton.ModelFlags.SHAPE_PROPERTIES)
