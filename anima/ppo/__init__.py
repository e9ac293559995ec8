"""PPO in JAX + flax + optax: networks, normalization, checkpoints, the learner."""
