"""The biped task as a Gymnasium env (issue 28): ``bipedrl/BipedWalk-v0``
(:mod:`bipedrl.envs.biped_walk`).

Registered when this package is imported (Gymnasium: the ``rl`` extra)::

    import gymnasium, bipedrl.envs
    env = gymnasium.make("bipedrl/BipedWalk-v0")            # slope_walk under hybrid
    env = gymnasium.make("bipedrl/BipedWalk-v0", experiment="flat_walk",
                         overrides=["terrain.slope_x_deg=1"])

or without the import: ``gymnasium.make("bipedrl.envs:bipedrl/BipedWalk-v0")``. Its settings
(``env.*`` of the config) live in :mod:`bipedrl.rl_settings`, which needs no Gymnasium.
"""

ENV_ID = "bipedrl/BipedWalk-v0"


def register_envs() -> None:
    """Register ``bipedrl/BipedWalk-v0`` with Gymnasium (idempotent; a no-op without it)."""
    try:
        import gymnasium
    except ImportError:
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="bipedrl.envs.biped_walk:BipedWalkEnv",
                           disable_env_checker=True)


register_envs()
