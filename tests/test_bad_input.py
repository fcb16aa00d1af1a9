"""Bad input fails early with a message that names the culprit."""

import pytest

from consjump.cli import main
from consjump.config import LowLevelEnvConfig, apply_overrides
from consjump.envs.sim import resolve_device
from consjump.scenes.builder import build_scene


def test_unknown_device():
    with pytest.raises(ValueError, match="unknown device 'cuda:7'"):
        resolve_device("cuda:7")


@pytest.mark.parametrize("n", [0, -3])
def test_num_envs_must_be_positive(n):
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs = n
    with pytest.raises(ValueError, match="num_envs must be positive"):
        cfg.validate()
    with pytest.raises(ValueError, match="num_envs must be positive"):
        build_scene(n, with_gate=False, contact_gap=0.01, device="cpu")


def test_missing_model_file(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(FileNotFoundError, match="nope.xml"):
        build_scene(1, robot_file=missing, with_gate=False, contact_gap=0.01, device="cpu")


def test_model_file_with_wrong_joints(tmp_path):
    bad = tmp_path / "one_leg.xml"
    bad.write_text('<mujoco><worldbody><body name="trunk"><freejoint/><geom type="box" size=".1 .1 .1"/>'
                   '<body name="x"><joint name="FL_hip_joint" axis="1 0 0"/><geom type="sphere" size=".02"/>'
                   "</body></body></worldbody></mujoco>")
    with pytest.raises(ValueError, match="one_leg.xml: joints"):
        build_scene(1, robot_file=bad, with_gate=False, contact_gap=0.01, device="cpu")


@pytest.mark.parametrize("field,value,message", [
    ("l_out", (1.0, 0.7), "gate.l_out: lower bound"),
    ("thickness", (-0.1, 0.1), "gate sizes must be positive"),
    ("bar_width", (0.05, 0.5), "leaves no opening"),
])
def test_out_of_range_gate_sizes(field, value, message):
    cfg = LowLevelEnvConfig()
    setattr(cfg.gate, field, value)
    with pytest.raises(ValueError, match=message):
        cfg.validate()


@pytest.mark.parametrize("floor", [-0.1, float("inf"), float("nan")])
@pytest.mark.parametrize("name, unit", [("flight_height_floor", "height"), ("flight_time_floor", "time")])
def test_bad_flight_floor(name, unit, floor):
    cfg = apply_overrides(LowLevelEnvConfig(), [f"rewards.{name}=0.5"])
    assert getattr(cfg.rewards, name) == 0.5
    cfg.validate()
    setattr(cfg.rewards, name, floor)
    with pytest.raises(ValueError, match=f"rewards.{name} must be a finite {unit}"):
        cfg.validate()


def test_unknown_reward_term_and_bad_override():
    cfg = LowLevelEnvConfig()
    cfg.rewards.weights["flying"] = 1.0
    with pytest.raises(ValueError, match="unknown terms \\['flying'\\]"):
        cfg.validate()
    with pytest.raises(ValueError, match="no field 'nope'"):
        apply_overrides(LowLevelEnvConfig(), ["sim.nope=1"])
    with pytest.raises(ValueError, match="not of the form"):
        apply_overrides(LowLevelEnvConfig(), ["sim.num_envs"])
    for item in ["rewards.flight_height_floor=abc", "rewards.tracking_sharpness=true", "rewards.weights.torques=x"]:
        with pytest.raises(ValueError, match=f"override '{item}': this field is a number"):
            apply_overrides(LowLevelEnvConfig(), [item])
    cfg = apply_overrides(LowLevelEnvConfig(), ["rewards.flight_height_floor=1", "sim.num_envs=3"])
    assert isinstance(cfg.rewards.flight_height_floor, float) and cfg.rewards.flight_height_floor == 1.0
    assert isinstance(cfg.sim.num_envs, int) and cfg.sim.num_envs == 3


def test_override_sets_one_reward_weight_and_refuses_unknown_keys():
    default = LowLevelEnvConfig().rewards.weights
    cfg = apply_overrides(LowLevelEnvConfig(), ["rewards.weights.torques=-2e-5"])
    assert cfg.rewards.weights == {**default, "torques": -2e-5}
    assert LowLevelEnvConfig().rewards.weights == default  # the default factory is not mutated
    with pytest.raises(ValueError, match="no key 'flying' in weights; known: \\['action_rate'"):
        apply_overrides(LowLevelEnvConfig(), ["rewards.weights.flying=1.0"])
    with pytest.raises(ValueError, match="no config section 'torques'"):
        apply_overrides(LowLevelEnvConfig(), ["rewards.weights.torques.x=1.0"])


def test_switch_overrides_take_true_or_false_only():
    for text, expected in (("false", False), ("True", True), ("0", False), ("true", True)):
        assert apply_overrides(LowLevelEnvConfig(), [f"sim.use_graph={text}"]).sim.use_graph is expected
    with pytest.raises(ValueError, match="'sim.use_graph=ture': this field is a switch, give true or false"):
        apply_overrides(LowLevelEnvConfig(), ["sim.use_graph=ture"])


def test_cli_reports_bad_input_with_exit_code_2(capsys):
    assert main(["bench", "--num-envs", "0"]) == 2
    assert "num_envs must be positive" in capsys.readouterr().err
    assert main(["bench", "--device", "tpu"]) == 2
    assert "unknown device 'tpu'" in capsys.readouterr().err
