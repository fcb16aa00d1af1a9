"""The rsl_rl 5.5.1 runner config both levels share: SPEC's networks (actor and critic MLP [512, 256, 128], ELU,
observation normalisation) and legged_gym's PPO settings. Each trainer changes only what differs."""

from __future__ import annotations

MLP = [512, 256, 128]


def ppo_runner_cfg(init_std: float) -> dict:
    """`init_std`: initial action noise, in the units of the actions (joint offsets or velocity commands)."""
    return {
        "num_steps_per_env": 24,
        "save_interval": 50,
        # "critic" is the env's full critic observation (policy terms + privileged base linear velocity).
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": list(MLP),
            "activation": "elu",
            "obs_normalization": True,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": init_std, "std_type": "scalar"},
        },
        "critic": {"class_name": "MLPModel", "hidden_dims": list(MLP), "activation": "elu",
                   "obs_normalization": True},
        "algorithm": {
            "class_name": "PPO",
            "learning_rate": 1.0e-3,
            "schedule": "adaptive",
            "desired_kl": 0.01,
            "num_learning_epochs": 5,
            "num_mini_batches": 4,
            "gamma": 0.99,
            "lam": 0.95,
            "clip_param": 0.2,
            "entropy_coef": 0.01,
            "value_loss_coef": 1.0,
            "use_clipped_value_loss": True,
            "max_grad_norm": 1.0,
        },
        "logger": "tensorboard",
        "check_for_nan": True,
    }
