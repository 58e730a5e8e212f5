"""Compile (or load) every compiled kernel of the workspace into numba's cache.

``python -m hexapod_tools.warm_cache [--if-needed] [--json]``: runs the packages'
``warm_up()`` (kinematics, plant, controllers), prints the seconds each took, and marks
the cache directory as warm. ``--if-needed`` returns at once when the marker of this
kernel source (``hexapod_kinematics.jit.CACHE_DIR``) exists; ``scripts/setup.sh`` runs
it after every build so the first demo or node start does not compile. Cache
directories of other kernel sources beside the current one are removed once they are
an hour old.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import sys
import time

MARKER = ".warm"


def prune_stale(cache_dir: pathlib.Path, min_age_s: float = 3600.0) -> list[str]:
    """Remove the sibling cache directories of other kernel sources warmed more than
    ``min_age_s`` ago (a younger one may belong to a build still in use); returns their names."""
    removed = []
    parent = cache_dir.parent
    if not parent.is_dir():
        return removed
    now = time.time()
    for d in parent.iterdir():
        marker = d / MARKER
        if (d.is_dir() and d.name != cache_dir.name and len(d.name) == 16 and marker.exists()
                and now - marker.stat().st_mtime > min_age_s):
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d.name)
    return removed


def warm_all() -> dict:
    """Run every package's warm_up(); returns the seconds per package and in total."""
    from hexapod_control.warmup import warm_up as control
    from hexapod_kinematics.warmup import warm_up as kinematics
    from hexapod_plant.warmup import warm_up as plant
    out = {}
    t0 = time.perf_counter()
    for name, fn in (("kinematics", kinematics), ("plant", plant), ("control", control)):
        out[name] = round(fn(), 3)
    out["total"] = round(time.perf_counter() - t0, 3)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--if-needed", action="store_true", help="skip when this kernel source is already warm")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    a = ap.parse_args(argv)
    from hexapod_kinematics import jit
    marker = jit.CACHE_DIR / MARKER
    if a.if_needed and marker.exists():
        print(f"[warm_cache] kernels already cached in {jit.CACHE_DIR}")
        return 0
    secs = warm_all()
    jit.CACHE_DIR.mkdir(parents=True, exist_ok=True)
    marker.write_text(json.dumps(secs) + "\n")
    removed = prune_stale(jit.CACHE_DIR)
    if a.json:
        print(json.dumps({"cache_dir": str(jit.CACHE_DIR), "seconds": secs, "pruned": removed}))
    else:
        print(f"[warm_cache] kernels compiled or loaded in {secs['total']:.1f} s "
              f"(kinematics {secs['kinematics']:.1f}, plant {secs['plant']:.1f}, control {secs['control']:.1f}) "
              f"into {jit.CACHE_DIR}" + (f"; removed {len(removed)} stale" if removed else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
