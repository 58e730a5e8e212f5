"""Start-up benchmark: ``scripts/bench.sh startup``; prints ONE JSON line.

* ``cold_compile_s``: every kernel compiled from an empty cache: the wall time of a fresh
  ``python -m hexapod_tools.warm_cache`` with ``NUMBA_CACHE_DIR`` an empty temporary
  directory (imports included: kernels with explicit signatures compile at import), with
  the packages' ``warm_up()`` seconds in ``cold_warm_up_s``; beside it ``warm_load_s``,
  the same process again on that cache.
* ``node_warm_start_s``: the slowest node, from ``Popen`` of its installed executable
  (``install/PKG/lib/PKG/NODE``, realtime defaults, the workspace's warm cache) to its
  ``ready`` log line (after its kernels ran once, before it spins), per node in
  ``nodes_s``; baseline in the same run: a bare rclpy node process (init, one node, a log
  line), ``bare_rclpy_node_start_s``. Target: node_warm_start_s <= 2.
"""
from __future__ import annotations

import json
import os
import pathlib
import selectors
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
NODES = (("hexapod_plant", "plant_node"), ("hexapod_control", "controller_node"),
         ("hexapod_kinematics", "kinematics_node"), ("hexapod_kinematics", "trajectory_node"))
BARE = ("import rclpy, rclpy.node; rclpy.init(); n = rclpy.node.Node('bare'); "
        "n.get_logger().info('ready'); import time; time.sleep(30)")
TARGET_NODE_START_S = 2.0


def _env(domain: int) -> dict:
    sys.path.insert(0, str(ROOT / "src" / "hexapod_ros"))
    from hexapod_ros.dds import localhost_env
    env = localhost_env(os.environ, ROOT / "config" / "fastdds_localhost.xml")
    env["ROS_DOMAIN_ID"] = str(domain)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _time_to_ready(cmd: list[str], env: dict, timeout_s: float = 120.0) -> float:
    """Seconds from Popen to the first output line containing 'ready'; the process is then stopped."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sel = selectors.DefaultSelector()
    sel.register(p.stdout, selectors.EVENT_READ)
    seen = []
    try:
        while time.perf_counter() - t0 < timeout_s:
            if not sel.select(timeout=1.0):
                if p.poll() is not None:
                    break
                continue
            line = p.stdout.readline()
            if not line:
                break
            seen.append(line)
            if "ready" in line:
                return time.perf_counter() - t0
        raise RuntimeError(f"{cmd[0]} gave no 'ready' line in {timeout_s} s:\n{''.join(seen[-20:])}")
    finally:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _warm_cache(env: dict) -> tuple[dict, float]:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "hexapod_tools.warm_cache", "--json"], env=env,
                       capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])["seconds"], time.perf_counter() - t0


def main() -> int:
    env = _env(domain=97)
    with tempfile.TemporaryDirectory(prefix="hexapod-numba-") as cache:
        cold_env = dict(env, NUMBA_CACHE_DIR=cache)
        cold, cold_proc = _warm_cache(cold_env)
        warm, warm_proc = _warm_cache(cold_env)
    subprocess.run([sys.executable, "-m", "hexapod_tools.warm_cache", "--if-needed"], env=env, check=True,
                   capture_output=True)
    nodes = {}
    for pkg, name in NODES:
        exe = ROOT / "install" / pkg / "lib" / pkg / name
        nodes[name] = round(_time_to_ready([str(exe)], env), 3)
    bare = _time_to_ready([sys.executable, "-c", BARE], env)
    slowest = max(nodes.values())
    print(json.dumps({
        "benchmark": "startup",
        "cold_compile_s": round(cold_proc, 3),
        "cold_warm_up_s": cold,
        "warm_load_s": round(warm_proc, 3),
        "warm_warm_up_s": warm,
        "node_warm_start_s": slowest,
        "nodes_s": nodes,
        "bare_rclpy_node_start_s": round(bare, 3),
        "target_node_warm_start_s": TARGET_NODE_START_S,
        "meets_node_warm_start": slowest <= TARGET_NODE_START_S,
        "python": sys.version.split()[0],
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
