"""A study folder's layout: ``plan.json``, ``tests/<soil>_seed<seed>/`` (one direct shear test
each), and the JSON writer every file of it goes through."""
from __future__ import annotations

import json
import math
import os

import numpy as np

from .._io import atomic_output

__all__ = ["PLAN_KEYS", "test_dir", "write_json", "jsonable", "finite"]

PLAN_KEYS = ("scale", "seeds", "soils", "overrides")


def test_dir(out: str, soil: str, seed: int) -> str:
    return os.path.join(out, "tests", f"{soil}_seed{seed}")


def write_json(path: str, obj) -> None:
    with atomic_output(path, ".json") as tmp, open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True, default=jsonable)


def jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)


def finite(v):
    """JSON has no NaN: non-finite numbers become null."""
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v
