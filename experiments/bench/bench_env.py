"""Environment throughput: steps per second (one step = one pick try), reset cost.

For each variant (an id and keyword arguments): the first ``reset`` (drop and settle a
fresh pile; with a pile cache it is also written), a second ``reset`` to the same seed
(read from the cache where there is one), then ``--steps`` steps of two kinds:

* **on a towel**: the action points at a pixel of a towel (from the ground truth in
  ``info``), so every step is a simulated pick try — the cost an agent pays per try;
* **random**: uniform random actions, continuing the episode; on the table most land
  outside the ROI and are scored without physics, so this is what early exploration costs.

Prints a Markdown table. Run it pinned to one core::

    MUJOCO_GL=egl taskset -c 0 python -m towelsim.experiments.bench.bench_env --steps 4
"""

from __future__ import annotations

import argparse
import tempfile
import time

import gymnasium as gym
import numpy as np

import towelsim
from towelsim.presets import get_preset

#: (label, id, keyword arguments); the cache directory is filled in per run
VARIANTS = (
    ("table default (5 square towels, 848x480)", "towelsim/TowelPickTable-v0", {}),
    ("basket default (5 towels, 848x480)", "towelsim/TowelPickBasket-v0", {}),
    (
        "table cheap (2 square towels, /4 = 212x120, cache)",
        "towelsim/TowelPickTable-v0",
        {"num_towels": 2, "decimation": 4, "pile_cache": True},
    ),
    (
        "table cheapest (1 square towel, /4, cache)",
        "towelsim/TowelPickTable-v0",
        {"num_towels": 1, "decimation": 4, "pile_cache": True},
    ),
)


def on_a_towel(info: dict) -> np.ndarray:
    """An action at the middle pixel (in raster order) of the towels seen."""
    ids = info["towel_ids"]
    rows, cols = np.nonzero(ids)
    if not len(rows):
        return np.array([-1.0, -1.0, 0.0], np.float32)
    k = len(rows) // 2
    h, w = ids.shape
    return np.array([2 * cols[k] / (w - 1) - 1, 2 * rows[k] / (h - 1) - 1, 0.0], np.float32)


def measure(env_id: str, kwargs: dict, steps: int, seed: int, cache_dir: str) -> dict:
    if kwargs.get("pile_cache") is True:  # a fresh directory, not the user's cache
        kwargs = dict(kwargs, pile_cache=cache_dir)
    env = gym.make(env_id, **kwargs)
    t0 = time.perf_counter()
    _, info = env.reset(seed=seed)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    _, info = env.reset(seed=seed)
    second = time.perf_counter() - t0
    towel_s, gns = _steps(env, info, steps, on_a_towel)
    env.action_space.seed(seed)  # random steps continue the episode
    random_s, _ = _steps(env, info, steps, lambda info: env.action_space.sample())
    env.close()
    return {"first_reset": first, "reset": second, "towel": towel_s, "random": random_s, "gn": gns}


def _steps(env: gym.Env, info: dict, steps: int, act) -> tuple[list[float], list[int]]:
    times, gns = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        _, _, terminated, truncated, info = env.step(act(info))
        times.append(time.perf_counter() - t0)
        gns.append(info["gn"])
        if terminated or truncated:  # a new pile, not timed
            _, info = env.reset()
    return times, gns


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="TowelPick env steps per second")
    p.add_argument("--steps", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", nargs="*", type=int, help="indices of VARIANTS to run")
    p.add_argument("--preset", default=None, help="physics preset (default: towelsim's)")
    args = p.parse_args(argv)
    gym.register_envs(towelsim)
    print(f"# physics preset: {get_preset(args.preset).name}")
    print(
        "| variant | first reset (s) | reset again (s) | steps/s on a towel (s/step) "
        "| steps/s random (s/step) | GN on a towel |"
    )
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as cache:
        for k, (label, env_id, kwargs) in enumerate(VARIANTS):
            if args.only and k not in args.only:
                continue
            m = measure(env_id, dict(kwargs, preset=args.preset), args.steps, args.seed, cache)
            print(
                f"| {label} | {m['first_reset']:.1f} | {m['reset']:.2f} | {_rate(m['towel'])} "
                f"| {_rate(m['random'])} | {','.join(map(str, m['gn']))} |",
                flush=True,
            )
    return 0


def _rate(times: list[float]) -> str:
    if not times:
        return "-"
    mean = float(np.mean(times))
    return f"{1 / mean:.3f} ({mean:.2f}, n={len(times)})"


if __name__ == "__main__":
    raise SystemExit(main())
