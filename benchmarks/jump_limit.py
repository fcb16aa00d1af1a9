"""What the motor model can power at all: a cross-entropy search over open-loop jumps, for flight or for clearance.

The paper's Aliengo flies ~0.44 s through the gate; our low level's bound flies 0.31 s with its take-off on the
torque-speed line (TRAINING.md, session 12). Whether that line, rather than the policy, caps the leap is a question
about the robot model, and a search without a policy answers it. On the CPU, every randomisation off, each candidate
holds a left-right symmetric schedule of joint targets (front and rear thigh and calf, `--knots` piecewise-constant
knots of two 50 Hz steps each, then one held knot through the flight and the landing), from the settled nominal
stance or, with --policy, from a low level's own run at a command. `--objective flight` keeps the schedules with the
longest flight (nothing on the ground, ending on the feet, standing 0.3 s later); `--objective clearance` those under
which a best-placed gate may have the highest lower edge (benchmarks/bar_clearance.py) up to 0.3 s after such a
flight, with the trunk pitched no more than --max-pitch-deg; either optionally only while keeping a forward speed.
`--leaps N` asks whether the motors can fly such a leap again and again, as a running jump does: the knots are one
cycle, played N times in a row before the held knot, and the flight objective keeps the longest shortest flight of N
landed flights, each taking off within --max-stance-s of the last touchdown.
Run it once per motor line (`--no-load-speed-scale`: 1 is our model; a large value, e.g. 1000, is a flat clip at the
peak torque, as legged_gym and AMP_for_hardware clip) and compare.

usage: python benchmarks/jump_limit.py [--no-load-speed-scale 1.0] [--worlds 256] [--generations 30] [--seed 0]
       [--policy checkpoints/low/policy.pt --command 2.4 --lead-in-s 2.0 --min-flight-speed 2.0]
       [--objective flight|clearance] [--leaps 3 --knots 16 --max-stance-s 0.3] [--out result.json]
       [--record jump.npz]
With --policy the jump starts from that low level's run at the command instead of from standing: all worlds run the
same (no randomisation) until the schedule takes over, --lead-in-s later. Prints per generation the best flight, its
rise, the lower edge it clears (clearance only) and the elites' mean flight; --out writes the best schedule and its
figures, --record the best jump as a rollout file (`consjump view`, benchmarks/leap_limits.py,
benchmarks/bar_clearance.py; benchmarks/bar_clearance_check.py replays a result against the simulator's contacts)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from consjump.atomic import write_json
from consjump.config import LowLevelEnvConfig, as_dict
from consjump.envs.low_level import LowLevelEnv
from consjump.envs.sim import quiet_warp
from consjump.evaluation.clearance import BAR_DEPTH_M, cleared_edge, sim_shape_points, world_points
from consjump.policy import load_low_level_policy
from consjump.motions.rotations import pitch_of
from consjump.record import record_low_level
from consjump.scenes import aliengo

quiet_warp()
SETTLE_STEPS = 15  # standing lead-in: zero action while the robot drops from the init height onto its feet
STEPS_PER_KNOT = 2
HOLD_STEPS = 45  # the last knot is held this long, through the flight, the landing and LANDED_STEPS after it
LANDED_STEPS = 15  # a flight counts only if, 0.3 s after touching down, the robot has not been reset and stands
STANDING_HEIGHT = 0.25  # m of base height that counts as standing (settled nominal stance: 0.335 m)
TARGETS = 4  # front thigh, front calf, rear thigh, rear calf (hips at nominal, left = right)
ACTION_BOUND = 8.0  # action units (q* = q_nominal + action_scale * a): 2 rad at the default scale


def jump_env(worlds: int, no_load_speed_scale: float, seed: int, v_x: float, gate: bool = False) -> LowLevelEnv:
    """A low-level env with every randomisation off, the robot started upright facing +x and the command (v_x, 0, 0),
    so every world is the same until the schedules differ; with `gate`, one gate per world (placed by the caller)."""
    cfg = LowLevelEnvConfig()
    cfg.gate.enabled = gate
    cfg.sim.num_envs, cfg.sim.device, cfg.sim.seed = worlds, "cpu", seed
    cfg.actuator.no_load_speed_scale = no_load_speed_scale
    r = cfg.randomization
    r.added_mass, r.motor_strength, r.motor_offset, r.latency = (0.0, 0.0), (1.0, 1.0), (0.0, 0.0), (0.0, 0.0)
    cfg.init.joint_noise, cfg.init.yaw_range = 0.0, 0.0
    cfg.commands.v_x, cfg.commands.v_y, cfg.commands.w_z = (v_x, v_x), (0.0, 0.0), (0.0, 0.0)
    return LowLevelEnv(cfg)


def schedule_actions(params: np.ndarray, cycles: int = 1) -> np.ndarray:
    """(W, knots + 1, 4) symmetric targets -> (T, W, 12) actions of the open-loop part of the rollout: the first
    `knots` knots of STEPS_PER_KNOT steps each, played `cycles` times in a row as a running jump repeats its cycle,
    then the last knot held HOLD_STEPS."""
    w, k = params.shape[:2]
    leg = np.zeros((w, k, aliengo.NUM_LEGS, len(aliengo.JOINT_KINDS)), np.float32)
    leg[:, :, :2, 1], leg[:, :, :2, 2] = params[:, :, None, 0], params[:, :, None, 1]  # FL, FR
    leg[:, :, 2:, 1], leg[:, :, 2:, 2] = params[:, :, None, 2], params[:, :, None, 3]  # RL, RR
    knots = leg.reshape(w, k, aliengo.NUM_JOINTS)
    cycle = np.repeat(knots[:, :-1], STEPS_PER_KNOT, axis=1)
    per_step = np.concatenate([cycle] * cycles + [np.repeat(knots[:, -1:], HOLD_STEPS, axis=1)], axis=1)
    return per_step.transpose(1, 0, 2)


def landed_flights(airborne: np.ndarray, feet_down: np.ndarray, base_x: np.ndarray, base_z: np.ndarray,
                   alive: np.ndarray, dt: float, start: int, leaps: int = 1, max_stance_steps: int = 0):
    """Per world, the best series of `leaps` airborne runs (no part of the robot on the ground) that start at step
    `start` or later, each landing on a foot, each after the first taking off again no more than max_stance_steps
    after the one before landed, the last followed by no reset for LANDED_STEPS and the base then at STANDING_HEIGHT
    or above (folding the legs to drop onto the calves or the trunk is no flight, nor is one that ends in a crash or
    a sprawl). Best is the longest shortest flight; with leaps=1, the longest landed flight. Returns its shortest
    flight's duration (s), the smallest of its flights' rises from the last step on the ground before each to its
    apex (m, as benchmarks/leap_limits.py measures the bound's), the base's mean forward speed from the first take-off
    to the last touchdown (m/s), the step LANDED_STEPS after the last touchdown, and per world the series as
    (take-off, touchdown) step pairs. Worlds without one get 0, NaN, NaN, -1 and []."""
    steps, worlds = airborne.shape
    duration, rise, speed = np.zeros(worlds), np.full(worlds, np.nan), np.full(worlds, np.nan)
    settled, series = np.full(worlds, -1), [[] for _ in range(worlds)]
    for w in range(worlds):
        flights = []  # (take-off, touchdown) of every airborne run after start that lands on a foot
        t = start
        while t < steps and airborne[t - 1, w]:  # a flight under way when the schedule starts is the lead-in's
            t += 1
        while t < steps:
            if not airborne[t, w]:
                t += 1
                continue
            end = t
            while end < steps and airborne[end, w]:
                end += 1
            if end < steps and feet_down[end, w]:
                flights.append((t, end))
            t = end
        for i in range(len(flights) - leaps + 1):
            run = flights[i:i + leaps]
            if any(nxt[0] - prev[1] > max_stance_steps for prev, nxt in zip(run, run[1:])):
                continue
            after = run[-1][1] + LANDED_STEPS
            if not (after < steps and alive[after, w] and base_z[after, w] >= STANDING_HEIGHT):
                continue
            shortest = min(end - t for t, end in run) * dt
            if shortest > duration[w]:
                (t0, _), (_, t1) = run[0], run[-1]
                duration[w], settled[w], series[w] = shortest, after, run
                speed[w] = (base_x[t1 - 1, w] - base_x[t0 - 1, w]) / ((t1 - t0) * dt)
                rise[w] = min(base_z[t:end, w].max() - base_z[t - 1, w] for t, end in run)
    return duration, rise, speed, settled, series


SPEED_PENALTY = 1.0  # score lost per m/s that a flight's mean forward speed falls short of --min-flight-speed


def series_score(out: dict[str, np.ndarray], dt: float, start: int, min_speed: float, leaps: int,
                 max_stance_steps: int):
    """(landed_flights' figures of the best series of `leaps` flights, search score): the series' score where a
    world has one, else its best single flight's score less 1, so a longer first leap pays until a series lands."""
    args = out["air"], out["feet"], out["x"], out["z"], out["alive"], dt, start
    one = landed_flights(*args)
    value = score(*one[:3], out["z"], out["alive"], start, min_speed)
    if leaps == 1:
        return one, value
    many = landed_flights(*args, leaps, max_stance_steps)
    return many, np.where(many[0] > 0, score(*many[:3], out["z"], out["alive"], start, min_speed), value - 1.0)


def score(duration: np.ndarray, rise: np.ndarray, speed: np.ndarray, base_z: np.ndarray, alive: np.ndarray,
          start: int, min_speed: float) -> np.ndarray:
    """What the search maximises: the landed flight's duration, its rise breaking ties (20 ms steps give many),
    less SPEED_PENALTY per m/s short of min_speed (a high jump that stops the run carries no robot through a gate at
    speed); without a landed flight, the base's highest point over its height at `start` minus 1, so lifting still
    pays."""
    lift = np.where(alive[start:], base_z[start:] - base_z[start - 1], -np.inf).max(0)
    return np.where(duration > 0, duration + 0.1 * np.nan_to_num(rise) - SPEED_PENALTY * shortfall(speed, min_speed),
                    lift - 1.0)


def shortfall(speed: np.ndarray, min_speed: float) -> np.ndarray:
    """How far (m/s) each speed falls short of min_speed; 0 where there is no speed (NaN: no flight)."""
    finite = np.isfinite(speed)
    return np.where(finite, np.maximum(0.0, min_speed - np.where(finite, speed, 0.0)), 0.0)


def jump_clearance(body_q: np.ndarray, geometry, start: int, settled: np.ndarray, thickness: float,
                   max_pitch_deg: float) -> np.ndarray:
    """Per world, the highest gate lower edge (bar depth `thickness`) a best-placed gate has below the robot from the
    schedule's start to `settled` (landed_flights: LANDED_STEPS after a landed flight; benchmarks/bar_clearance.py);
    NaN without a landed flight, when the robot passes no whole body length, or when the trunk pitches beyond
    max_pitch_deg on the way (a rearing hop on the hind legs clears a plane too, but carries no robot through a gate
    and falls)."""
    local, radii, bodies = geometry
    edge = np.full(len(settled), np.nan)
    for w in np.flatnonzero(settled > 0):
        poses = body_q[start:settled[w] + 1, w]
        if np.degrees(np.abs(pitch_of(poses[:, 0, 3:]))).max() > max_pitch_deg:
            continue
        base = poses[:, 0, :3]
        e = cleared_edge(world_points(poses, local, bodies), radii, base, thickness)[0]
        edge[w] = e if np.isfinite(e) else np.nan
    return edge


def rollout(env: LowLevelEnv, lead_in, lead_in_steps: int, schedule: np.ndarray) -> dict[str, np.ndarray]:
    """Reset every world, let lead_in (observation -> actions) drive for lead_in_steps, then play the (T, W, 12)
    schedule; returns per-step base position (x, z), airborne (nothing on the ground), a foot on the ground, alive
    (no reset yet), a robot-gate contact (always False without gates), torques, joint speeds and body poses."""
    env.reset_worlds(torch.ones(env.num_envs, dtype=torch.bool))
    obs = env.get_observations()["policy"]
    air, feet, alive, gate, tau, qd, body_q = [], [], [], [], [], [], []
    living = np.ones(env.num_envs, bool)
    for t in range(lead_in_steps + len(schedule)):
        with torch.no_grad():
            a = lead_in(obs) if t < lead_in_steps else torch.from_numpy(schedule[t - lead_in_steps])
        obs_td, _, done, _ = env.step(a)
        obs = obs_td["policy"]
        living &= done.numpy() < 0.5
        air.append(env.sim.all_feet_air.numpy() > 0.5)  # no foot and no other body on the ground
        feet.append((env.sim.foot_contact.numpy() > 0.5).any(-1))
        alive.append(living.copy())  # copies throughout: on the CPU .numpy() is a view of the live state
        gate.append(env.sim.gate_contact_points.numpy() > 0)
        tau.append(env.sim.torques.numpy().copy())
        qd.append(env.sim.state_0.joint_qd.numpy().reshape(env.num_envs, -1)[:, 6:].copy())
        body_q.append(env.sim.state_0.body_q.numpy().reshape(env.num_envs, env.sim.layout.bodies_per_world, 7).copy())
    out = {k: np.stack(v) for k, v in dict(air=air, feet=feet, alive=alive, gate=gate, tau=tau, qd=qd,
                                           body_q=body_q).items()}
    out["x"], out["z"] = out["body_q"][..., 0, 0], out["body_q"][..., 0, 2]  # the trunk's origin is the base
    return out


def lead_in_driver(args, env: LowLevelEnv):
    """(observation -> actions, steps): the low-level policy's run at the command, or standing still to settle."""
    if args.policy is None:
        return (lambda obs: torch.zeros(obs.shape[0], env.num_actions)), SETTLE_STEPS
    policy = load_low_level_policy(args.policy)
    return policy, int(round(args.lead_in_s / env.control_dt))


def search(args) -> dict:
    env = jump_env(args.worlds, args.no_load_speed_scale, args.seed, args.command if args.policy else 0.0)
    lead_in, start = lead_in_driver(args, env)
    geometry = sim_shape_points(env.sim)
    rng = np.random.default_rng(args.seed)
    shape = (args.knots + 1, TARGETS)
    max_stance_steps = int(round(args.max_stance_s / env.control_dt))
    mean, std = np.zeros(shape), np.full(shape, args.init_std)
    elites = max(2, args.worlds // 8)
    best = {"score": -np.inf}
    min_speed = -np.inf if args.min_flight_speed is None else args.min_flight_speed
    for gen in range(args.generations):
        params = np.clip(mean + std * rng.standard_normal((args.worlds, *shape)), -ACTION_BOUND, ACTION_BOUND)
        params[0] = best["params"] if "params" in best else mean  # keep the best so far in the population
        out = rollout(env, lead_in, start, schedule_actions(params, args.leaps))
        (duration, rise, speed, settled, series), value = series_score(out, env.control_dt, start, min_speed,
                                                                       args.leaps, max_stance_steps)
        edge = np.full(args.worlds, np.nan)
        if args.objective == "clearance":
            edge = jump_clearance(out["body_q"], geometry, start, settled, args.thickness, args.max_pitch_deg)
            value = np.where(np.isfinite(edge), np.nan_to_num(edge) - SPEED_PENALTY * shortfall(speed, min_speed),
                             value - 2.0)
        order = np.argsort(-value)
        top = order[:elites]
        valid = np.isfinite(edge) if args.objective == "clearance" else duration > 0
        fast = np.flatnonzero(valid & (np.nan_to_num(speed, nan=-np.inf) >= min_speed))
        i = fast[np.argmax(value[fast])] if len(fast) else None
        if i is not None and value[i] > best["score"]:
            on_line = aliengo.on_torque_line(out["tau"][start:, i], out["qd"][start:, i], args.no_load_speed_scale)
            best = {"score": float(value[i]), "flight_s": float(duration[i]), "rise": float(rise[i]),
                    "speed": float(speed[i]), "edge": float(edge[i]), "params": params[i].copy(), "generation": gen,
                    "steps_on_line": int(on_line.any(-1).sum()),
                    "series": [((t0 - start) * env.control_dt, (t1 - start) * env.control_dt) for t0, t1 in series[i]]}
        mean = 0.7 * params[top].mean(0) + 0.3 * mean
        std = 0.7 * params[top].std(0) + 0.3 * std + args.min_std
        print(f"gen {gen:3d}: top score's flight {duration[order[0]]:.2f} s, rise {rise[order[0]]:.3f} m, lower edge "
              f"cleared {edge[order[0]]:.3f} m at {speed[order[0]]:.2f} m/s; elite mean flight "
              f"{duration[top].mean():.3f} s; landed flights in {np.mean(duration > 0):.0%} of worlds, {len(fast)} "
              "valid and fast enough", flush=True)
    if "params" not in best:
        raise SystemExit(f"no valid jump at {min_speed} m/s or more in {args.generations} generations")
    return {"no_load_speed_scale": args.no_load_speed_scale, "lead_in": args.policy or "standing",
            "command_v_x": args.command if args.policy else 0.0, "lead_in_s": start * env.control_dt,
            "worlds": args.worlds, "generations": args.generations, "seed": args.seed, "knots": args.knots,
            "leaps": args.leaps, "max_stance_s": args.max_stance_s,
            "best_series_s": best["series"],
            "min_flight_speed": args.min_flight_speed, "best_rise_m": best["rise"], "best_flight_s": best["flight_s"],
            "best_flight_speed": best["speed"], "objective": args.objective, "bar_depth": args.thickness,
            "max_pitch_deg": args.max_pitch_deg,
            "best_lower_edge_cleared_m": best["edge"] if np.isfinite(best["edge"]) else None,
            "found_in_generation": best["generation"],
            "best_steps_with_a_joint_on_the_line": best["steps_on_line"], "best_schedule": best["params"].tolist()}


def record_best(args, result: dict, path: str) -> None:
    """Write the best jump, lead-in included, as a `consjump record` rollout of one world (for `consjump view` and
    benchmarks/leap_limits.py)."""
    env = jump_env(1, args.no_load_speed_scale, args.seed, result["command_v_x"])
    lead_in, start = lead_in_driver(args, env)
    schedule = schedule_actions(np.asarray(result["best_schedule"])[None], result["leaps"])
    step = [0]

    def replay(obs) -> torch.Tensor:
        t, step[0] = step[0], step[0] + 1
        return lead_in(obs["policy"]) if t < start else torch.from_numpy(schedule[t - start])

    env.reset_worlds(torch.ones(1, dtype=torch.bool))
    rollout = record_low_level(env, {"jump": replay}, start + len(schedule), info={"config": as_dict(env.cfg)})
    print(f"wrote {rollout.save(path)}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--no-load-speed-scale", type=float, default=1.0)
    p.add_argument("--worlds", type=int, default=256)
    p.add_argument("--generations", type=int, default=30)
    p.add_argument("--knots", type=int, default=10)
    p.add_argument("--init-std", type=float, default=3.0)
    p.add_argument("--min-std", type=float, default=0.05)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policy", help="low-level checkpoint that runs before the jump (default: stand still)")
    p.add_argument("--command", type=float, default=2.4, help="its v_x command (m/s)")
    p.add_argument("--lead-in-s", type=float, default=2.0, help="how long it runs before the schedule starts")
    p.add_argument("--min-flight-speed", type=float,
                   help="count only flights whose base moves forward this fast on average (m/s; default: any)")
    p.add_argument("--leaps", type=int, default=1,
                   help="play the knots this many times in a row and keep the longest shortest of as many landed "
                        "flights in a row (default: one)")
    p.add_argument("--max-stance-s", type=float, default=0.3,
                   help="--leaps 2 or more: the most time on the ground between one touchdown and the next take-off")
    p.add_argument("--out")
    p.add_argument("--record", help="write the best jump as a rollout file here")
    p.add_argument("--objective", choices=("flight", "clearance"), default="flight",
                   help="flight: the longest landed flight; clearance: the highest gate lower edge cleared "
                        "(benchmarks/bar_clearance.py) from the schedule's start to 0.3 s after a landed flight")
    p.add_argument("--thickness", type=float, default=BAR_DEPTH_M, help="bar depth for --objective clearance (m)")
    p.add_argument("--max-pitch-deg", type=float, default=30.0,
                   help="--objective clearance: the trunk's nose-up or -down angle may not exceed this (deg)")
    args = p.parse_args()
    if args.leaps < 1:
        p.error(f"--leaps must be 1 or more, got {args.leaps}")
    result = search(args)
    series = ", ".join(f"{t0:.2f} .. {t1:.2f}" for t0, t1 in result["best_series_s"])
    print(f"best: shortest flight {result['best_flight_s']:.2f} s (flights at {series} s into the schedule), lowest "
          f"rise {result['best_rise_m']:.3f} m at {result['best_flight_speed']:.2f} m/s (generation "
          f"{result['found_in_generation']})")
    if args.record:
        record_best(args, result, args.record)
    if args.out:
        write_json(args.out, result)
    else:
        print(json.dumps({k: v for k, v in result.items() if k != "best_schedule"}))


if __name__ == "__main__":
    main()
