"""Planned joint paths kept on disk, keyed by everything a plan depends on.

Planning the ISO path solves the IK at each of its ~2900 points (about 2 s of CPU here), and
every run plans it: each graph's trajectory node, bring-up (for the run's duration), each
headless run. The same inputs always give the same table, so the table is computed once and read
back bit for bit (`.npy` keeps float64 exactly), as numba caches its compiled kernels.

The key is a SHA-256 of the path spec, the start posture, the joint limits, the URDF, the source
of every module the computation runs, those modules' constants as they are at the call (a
constant patched at run time, as tests do, is a new key too) and the numpy and Pinocchio
versions: any change to them is a new key, never a stale table. A plan that fails (an
unreachable point) is never cached.

Where: $RRCSIM_CACHE_DIR, else $XDG_CACHE_HOME/rrcsim, else ~/.cache/rrcsim;
RRCSIM_CACHE_DIR=off turns the cache off. A directory that cannot be written only costs the
time: the plan is computed as if there were no cache.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["CACHE_ENV", "cache_dir", "cached_table", "module_constants", "source_digest"]

CACHE_ENV = "RRCSIM_CACHE_DIR"


def cache_dir() -> Path | None:
    """The cache's directory, or None when RRCSIM_CACHE_DIR=off."""
    named = os.environ.get(CACHE_ENV, "")
    if named.lower() == "off":
        return None
    if named:
        return Path(named)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "rrcsim"


@functools.lru_cache(maxsize=None)
def source_digest(*paths: str) -> bytes:
    """SHA-256 of these files' bytes, in order (read once per process)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes())
    return digest.digest()


def module_constants(*modules) -> bytes:
    """The modules' public numbers, strings, tuples and arrays as they are now."""
    parts = []
    for module in modules:
        for name, value in sorted(vars(module).items()):
            if name.startswith("_"):
                continue
            if isinstance(value, np.ndarray):
                parts.append(f"{name} {value.dtype} {value.shape}".encode() + value.tobytes())
            elif isinstance(value, (bool, int, float, str, tuple)):
                parts.append(f"{name} {value!r}".encode())
    return b"\0".join(parts)


def cached_table(
    kind: str, key_parts: tuple[bytes, ...], compute: Callable[[], np.ndarray]
) -> np.ndarray:
    """compute() -> a float64 array, or the same array read back from an earlier call with the
    same key (kind names the table, e.g. "iso_joint_path")."""
    where = cache_dir()
    if where is None:
        return compute()
    key = hashlib.sha256(b"\0".join((kind.encode(), *key_parts))).hexdigest()
    path = where / kind / f"{key}.npy"
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError):  # absent, or a file cut short: computed again
        pass
    table = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # written beside, then renamed: a concurrent reader sees the whole table or none
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp", delete=False) as f:
            np.save(f, table, allow_pickle=False)
        os.replace(f.name, path)
    except OSError:
        pass
    return table
