"""Load any trained dexgym policy from a file: BC checkpoints (.pt) and SB3 models (.zip)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def load_policy(path: str | Path, env_id: str | None = None, algo: str | None = None) -> tuple[Any, dict[str, Any]]:
    """(policy with ``predict``, env kwargs it expects) from a checkpoint file.

    ``algo`` names the SB3 algorithm of a ``.zip`` that has no ``train.py`` config beside it.

    Raises:
        ValueError: unknown file type, or a policy trained for another env than ``env_id``.
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"--model {path}: no such file")
    if path.suffix == ".pt":
        from agents.bc import load_bc_policy

        policy = load_bc_policy(path)
        if env_id is not None and policy.env_id != env_id:
            raise ValueError(f"{path} was trained on {policy.env_id}, not {env_id}")
        return policy, dict(policy.env_kwargs)
    if path.suffix == ".zip":
        from agents.sb3 import load_sb3_policy

        return load_sb3_policy(path, algo)
    raise ValueError(f"--model {path}: expected a BC checkpoint (.pt) or an SB3 model (.zip)")
