"""Configuration dataclasses of the simulation and the low-level task. Defaults are SPEC's figures; every
field can be overridden from the CLI (`--set section.field=value`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from consjump.kernels.rewards import TERMS


@dataclass
class SimConfig:
    num_envs: int = 16
    device: str = "cpu"
    seed: int = 0
    control_dt: float = 0.02  # 50 Hz policy
    substeps: int = 4  # 4 x 5 ms physics
    njmax: int = 160  # MuJoCo constraint rows per world (pyramidal cone: 4 rows per contact + joint limits)
    nconmax: int = 48  # MuJoCo contact points per world (random-action rollouts peaked at 21)
    contact_gap: float = 0.01  # m: contacts are generated within this distance
    robot_file: str | None = None  # None: the built-in Aliengo (scenes/assets/aliengo.xml)
    use_graph: bool = True  # capture the step in a Warp graph (CUDA graph on GPU)


@dataclass
class GateConfig:
    """Gate ranges of SPEC; the frame's bar width (l_out - l_in) / 2 is our choice (the paper is silent)."""

    enabled: bool = False
    x: tuple[float, float] = (1.2, 6.0)
    y: tuple[float, float] = (-1.8, 1.8)
    z: tuple[float, float] = (0.5, 0.63)
    l_out: tuple[float, float] = (0.7, 1.0)
    bar_width: tuple[float, float] = (0.05, 0.12)
    thickness: tuple[float, float] = (0.02, 0.1)


@dataclass
class ActuatorConfig:
    """model "pd": the analytic PD law with kp, kd; "net": an MLP actuator network read from net_file (TorchScript,
    see consjump.actuator_net). net_activation names its activation where the file does not say."""

    kp: float = 40.0
    kd: float = 1.0
    action_scale: float = 0.25
    model: str = "pd"  # "pd" | "net"
    net_file: str | None = None
    net_activation: str | None = None  # softsign | tanh | elu | relu
    # The motors' no-load speeds are the URDF's velocity limits times this (1 is our model, TRAINING.md); above 1
    # the torque-speed line gives more torque at speed, as Isaac Lab's DC motor with saturation_effort > effort_limit.
    no_load_speed_scale: float = 1.0


@dataclass
class RandomizationConfig:
    """Domain randomisation of SPEC. Mass is drawn once per world at build time; motor terms at every reset."""

    added_mass: tuple[float, float] = (-2.0, 2.0)  # kg on the trunk
    motor_strength: tuple[float, float] = (0.9, 1.1)
    motor_offset: tuple[float, float] = (-0.02, 0.02)  # rad, added to the joint target
    latency: tuple[float, float] = (0.0, 0.02)  # s, quantised to whole physics substeps


@dataclass
class CommandConfig:
    v_x: tuple[float, float] = (0.0, 2.4)
    v_y: tuple[float, float] = (-0.3, 0.3)
    w_z: tuple[float, float] = (-1.57, 1.57)
    resample_time: float = 10.0  # s; <= 0 samples only at reset
    # share of draws that turn in place (v_x = v_y = 0, w_z from its range); 0 is SPEC's uniform sampling
    in_place_share: float = 0.0


@dataclass
class RewardConfig:
    weights: dict[str, float] = field(default_factory=lambda: {name: w for name, _, w in TERMS})
    task_ratio: float = 0.8
    style_ratio: float = 0.2  # applied by AMPPPO (training.amp) to the discriminator's style reward
    reg_ratio: float = 0.5
    tracking_sharpness: float = 4.0  # the 4 in exp(-4 |error|^2)
    # feet_air_height is scaled by a ramp of the commanded v_x, 0 below lo and 1 above hi (our choice: the first
    # GPU run hopped at every speed for SPEC's ungated term); (0.0, 0.0) is SPEC's ungated term. gait_pace (not in
    # SPEC: its weight 0 is SPEC's reward) is scaled by the complement, 1 - ramp, so it pays where a pace is wanted.
    air_command_ramp: tuple[float, float] = (1.2, 2.0)
    # feet_air_height is also multiplied by exp(-4 |v_cmd_xy - v_xy|^2), the linear tracking kernel (our choice: a
    # resumed GPU run gave up speed for foot height, which the ungated term paid better; TRAINING.md, session 8).
    air_gated_by_tracking: bool = True
    # flight_base_height pays the base's height above this floor (m); 0 pays the whole height (kernels/rewards.py).
    flight_height_floor: float = 0.0
    # flight_duration pays a flight's length above this floor (s), once, at its touchdown (kernels/rewards.py). Our
    # choice: below the shipped bound's 0.31 s flights, so they earn a little and longer ones earn more per second.
    flight_time_floor: float = 0.25


@dataclass
class InitConfig:
    base_height: float = 0.40
    joint_noise: float = 0.05
    yaw_range: float = 3.14159


@dataclass
class TerminationConfig:
    episode_length_s: float = 20.0
    max_tilt: float = 1.0  # rad of roll or pitch
    fall_contact_force: float = 1.0  # N on trunk, hips or thighs ends the episode (on calves: no flight reward)


@dataclass
class LowLevelEnvConfig:
    sim: SimConfig = field(default_factory=SimConfig)
    gate: GateConfig = field(default_factory=GateConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    commands: CommandConfig = field(default_factory=CommandConfig)
    rewards: RewardConfig = field(default_factory=RewardConfig)
    init: InitConfig = field(default_factory=InitConfig)
    termination: TerminationConfig = field(default_factory=TerminationConfig)

    def validate(self) -> None:
        s = self.sim
        if s.num_envs <= 0:
            raise ValueError(f"sim.num_envs must be positive, got {s.num_envs}")
        if s.substeps <= 0 or s.control_dt <= 0:
            raise ValueError(f"sim.substeps and sim.control_dt must be positive, got {s.substeps}, {s.control_dt}")
        lo, hi = self.rewards.air_command_ramp
        if lo > hi:
            raise ValueError(f"rewards.air_command_ramp: lower end {lo} above upper end {hi}")
        for name, unit in (("flight_height_floor", "height >= 0 m"), ("flight_time_floor", "time >= 0 s")):
            if not 0.0 <= getattr(self.rewards, name) < float("inf"):
                raise ValueError(f"rewards.{name} must be a finite {unit}, got {getattr(self.rewards, name)}")
        unknown = set(self.rewards.weights) - {name for name, _, _ in TERMS}
        if unknown:
            raise ValueError(f"rewards.weights: unknown terms {sorted(unknown)}")
        g = self.gate
        for name in ("x", "y", "z", "l_out", "bar_width", "thickness"):
            lo, hi = getattr(g, name)
            if lo > hi:
                raise ValueError(f"gate.{name}: lower bound {lo} above upper bound {hi}")
        if g.l_out[0] <= 0 or g.bar_width[0] <= 0 or g.thickness[0] <= 0:
            raise ValueError(f"gate sizes must be positive: l_out {g.l_out}, bar_width {g.bar_width}, "
                             f"thickness {g.thickness}")
        if 2 * g.bar_width[1] >= g.l_out[0]:
            raise ValueError(f"gate.bar_width {g.bar_width} leaves no opening inside l_out {g.l_out}")
        if not 0.0 <= self.commands.in_place_share <= 1.0:
            raise ValueError(f"commands.in_place_share must lie in [0, 1], got {self.commands.in_place_share}")
        a = self.actuator
        if not a.no_load_speed_scale > 0:
            raise ValueError(f"actuator.no_load_speed_scale must be positive, got {a.no_load_speed_scale}")
        if a.model not in ("pd", "net"):
            raise ValueError(f"actuator.model must be 'pd' or 'net', got {a.model!r}")
        if a.model == "net" and not a.net_file:
            raise ValueError("actuator.model = 'net' needs actuator.net_file (a TorchScript actuator network)")


def as_dict(cfg) -> dict:
    return dataclasses.asdict(cfg)


def parse_override(item: str) -> tuple[list[str], object]:
    """`a.b.c=value` -> (["a", "b", "c"], value parsed as a Python literal, else the raw string)."""
    import ast

    if "=" not in item:
        raise ValueError(f"override {item!r} is not of the form section.field=value")
    path, raw = item.split("=", 1)
    try:
        return path.split("."), ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        return path.split("."), raw


def apply_overrides(cfg, overrides: list[str]):
    """Apply `section.field=value` strings to a nested dataclass config.

    A dict-valued field (the reward weights) takes `section.dict.key=value` for a key it already has, so one term's
    weight can change without restating the others; an unknown key is refused with the known ones listed.
    """
    for item in overrides:
        (*parents, leaf), value = parse_override(item)
        target = cfg
        for p in parents:
            if isinstance(target, dict) or not hasattr(target, p):
                raise ValueError(f"override {item!r}: no config section {p!r}")
            target = getattr(target, p)
        if isinstance(target, dict):
            if leaf not in target:
                raise ValueError(f"override {item!r}: no key {leaf!r} in {parents[-1]}; known: {sorted(target)}")
            target[leaf] = _as_number(item, target[leaf], value)
        elif not hasattr(target, leaf):
            raise ValueError(f"override {item!r}: no field {leaf!r} in {type(target).__name__}")
        elif isinstance(getattr(target, leaf), bool):
            setattr(target, leaf, _as_bool(item, value))
        else:
            setattr(target, leaf, _as_number(item, getattr(target, leaf), value))
    return cfg


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _as_number(item: str, current: object, value: object) -> object:
    """A numeric field takes a number (an integer given for a float field becomes a float), so a typo is refused here
    by name instead of failing later as a TypeError in validation or a kernel launch; other fields take the value."""
    if not _is_number(current):
        return value
    if not _is_number(value):
        raise ValueError(f"override {item!r}: this field is a number, got {value!r}")
    return float(value) if isinstance(current, float) else value


def _as_bool(item: str, value: object) -> bool:
    """A switch takes True/False, true/false or 1/0; anything else (a typo) is refused rather than read as truthy."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.lower() in ("true", "false"):
        return value.lower() == "true"
    raise ValueError(f"override {item!r}: this field is a switch, give true or false")
