"""A critic warm-up: the first N PPO updates of a resumed run train the critic alone, the actor (and an AMP runner's
discriminator) held exactly as loaded.

Why: a fresh critic's advantages are noise, and PPO acting on them wrecked a trained low level within ~80 iterations
(TRAINING.md, session 43: 46% of random gates against 82.7% with its own critic; with this warm-up, 80.4%, session
44). Two rsl_rl settings work against a warm-up, so it changes them while it lasts and puts them back after:
- the clipped value loss lets a value move at most clip_param from its rollout estimate per update, so a critic
  starting at 0 needs (return / clip_param) iterations before it can match the returns; the warm-up fits unclipped;
- the adaptive learning rate follows the actor's KL, which a held actor does not move (exactly 0 on CPU; any
  rounding gap between the rollout's and the update's batches would raise the rate 1.5x per mini-batch), so the
  warm-up holds the rate fixed at the run's configured one (a fresh critic's), and the rate after it is the one
  before it (a fresh-critic resume loads the actor's adapted rate and Adam state: checkpoints.py).
The actor's parameters get no gradients (so Adam leaves their moments as they were) and its observation normaliser is
put back after each update, so the actor that leaves the warm-up is bit for bit the one that entered it."""

from __future__ import annotations

import copy


def add_critic_warmup(alg, iterations: int, learning_rate: float) -> None:
    """Make the next `iterations` calls of alg.update (an rsl_rl PPO, or AMPPPO) critic-only, at `learning_rate`
    (a fresh critic learns at the run's configured rate, not at the rate the actor's resume adapted down to); later
    calls are unchanged. The loss dict of a warm-up update gains "critic_warmup": 1.0, which TensorBoard logs."""
    check_warmup_iterations(iterations)
    if iterations == 0:
        return
    full_update = alg.update
    remaining = iterations

    def update() -> dict[str, float]:
        nonlocal remaining
        if remaining == 0:
            return full_update()
        remaining -= 1
        return _critic_only_update(alg, full_update, learning_rate)

    alg.update = update


def check_warmup_iterations(iterations: int) -> None:
    if iterations < 0:
        raise ValueError(f"--critic-warmup must be >= 0 iterations, got {iterations}")


def _critic_only_update(alg, full_update, learning_rate: float) -> dict[str, float]:
    actor_state = copy.deepcopy(alg.actor.state_dict())  # parameters and the observation normaliser
    frozen = [p for p in alg.actor.parameters() if p.requires_grad]
    saved = {name: getattr(alg, name) for name in ("schedule", "use_clipped_value_loss", "learning_rate")}
    has_discriminator = hasattr(alg, "discriminator_held")
    for p in frozen:
        p.requires_grad_(False)
    alg.schedule, alg.use_clipped_value_loss, alg.learning_rate = "fixed", False, learning_rate
    for group in alg.optimizer.param_groups:
        group["lr"] = learning_rate
    if has_discriminator:  # the style reward the critic learns stays the loaded discriminator's
        alg.discriminator_held = True
    try:
        loss_dict = full_update()
    finally:
        for p in frozen:
            p.requires_grad_(True)
        for name, value in saved.items():
            setattr(alg, name, value)
        for group in alg.optimizer.param_groups:
            group["lr"] = saved["learning_rate"]
        alg.actor.load_state_dict(actor_state)
        if has_discriminator:
            alg.discriminator_held = False
    loss_dict["critic_warmup"] = 1.0
    return loss_dict
