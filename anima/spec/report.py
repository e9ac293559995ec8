"""The check report: what a spec derives, for ``anima check --json`` and the studio."""

from __future__ import annotations


def check_report(spec) -> dict:
    """What ``anima check --json`` prints (and the studio's ``POST /api/check``): the
    sizes of the spaces, the derived reward terms, the real-time items and the warnings."""
    from anima import env, symmetry

    char = spec.character_desc
    actions = symmetry.layout(char, spec.symmetry)
    return {
        "obs_dim": env.observation_size(spec),
        "action_dim": actions.dim,
        "full_action_dim": actions.full_dim,
        "rewards": [
            {"name": t.name, "label": t.label, "objective": t.objective, "tol_min": t.tol_min,
             "tol_max": t.tol_max, "priority": t.priority, "auto": t.auto}
            for t in spec.reward_terms()
        ],
        "realtime_info": [i.model_dump(mode="json") for i in spec.realtime_info],
        "realtime_positions": [p.model_dump(mode="json") for p in spec.realtime_positions],
        "symmetry": dict(spec.symmetry),
        "mirror": spec.mirror.model_dump(mode="json") if spec.mirror else None,
        "locks": {b: list(k) for b, k in spec.locks.items()},
        "lock_fade": None if spec.lock_fade is None else spec.lock_fade.model_dump(mode="json"),
        "perturbations": (spec.perturbations.model_dump(mode="json")
                          if spec.perturbations.active else None),
        "scene": spec.scene.type,
        "physics": spec.physics.model_dump(mode="json"),
        "warnings": list(spec.warnings),
    }
