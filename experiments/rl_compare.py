"""Planners, random grasps and an RL agent on the same environment, scored the same way.

Every policy runs the same episodes (episode ``e`` is ``env.reset(seed=seed + e)``, so the
same piles for everyone; with ``--pile-cache`` each pile is dropped and settled once) with
one loop, :func:`run_episodes`, and the same table: tries, success rate (GN = 1) and the
GN = 0 / 1 / >= 2 shares with Wilson 95 % intervals (``towelsim.reporting.stats.wilson``), failure
classes, mean return per episode.

With ``--train-steps N`` and the optional ``[rl]`` extra (``pip install towelsim[rl]``:
Stable-Baselines3) a small PPO agent is trained for ``N`` environment steps (pick tries)
on piles of other seeds and evaluated like the rest. It sees the depth image block-median
decimated to 30 × 53 (:class:`AgentObservation`). A few hundred tries, which is what a
laptop affords at seconds per try, is far too little to learn grasping: the point is the
shared loop, not the agent.

Usage::

    MUJOCO_GL=egl python -m towelsim.experiments.rl_compare --episodes 5 --num-towels 2 \\
        --pile-cache out/piles --out out/rl_compare [--train-steps 64]
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

import towelsim
from towelsim.reporting.stats import wilson
from towelsim.reporting.tally import failure_counts, gn_counts

DEFAULT_POLICIES = ("random", "highest_point", "convex_wrinkle")
#: training piles are drawn from seeds this far from the evaluation seeds
TRAIN_SEED_OFFSET = 1_000_000

Policy = Callable[[dict, dict], np.ndarray]


def run_episodes(env: gym.Env, policy: Policy, seeds: list[int]) -> list[dict]:
    """One record per try: episode seed, try index, GN, failure, reward, wall seconds. A
    step whose grasp was rejected as unreachable is not a try (``TowelPickConfig.replan``):
    the policy is asked again on the same frame, as the benchmark's planners are."""
    records = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            t0 = time.perf_counter()
            action = policy(obs, info)
            obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if info.get("rejected"):  # an unreachable grasp replanned around: not a try
                continue
            records.append(
                {
                    "seed": seed,
                    "try": info["tries"],
                    "gn": info["gn"],
                    "failure": info["failure"],
                    "reward": float(reward),
                    "wall_s": round(time.perf_counter() - t0, 3),
                }
            )
    return records


def summarize(name: str, records: list[dict]) -> dict:
    """Success rate and GN shares with Wilson 95 % intervals, failure counts, return."""
    counts = gn_counts(records)
    tries = counts.tries
    returns = collections.defaultdict(float)
    for r in records:
        returns[r["seed"]] += r["reward"]
    return {
        "policy": name,
        "episodes": len(returns),
        "tries": tries,
        "success": _interval(counts.gn1, tries),
        "gn_shares": {str(g): _interval(n, tries) for g, n in enumerate(counts.as_tuple())},
        "failures": failure_counts(records),
        "mean_return": float(np.mean(list(returns.values()))) if returns else float("nan"),
        "wall_s_per_try": float(np.mean([r["wall_s"] for r in records])) if records else 0.0,
    }


def _interval(count: int, tries: int) -> dict:
    w = wilson(count, tries)
    return {"count": count, "rate": w.estimate, "low": w.low, "high": w.high}


def format_table(summaries: list[dict]) -> str:
    """The comparison as a Markdown table."""
    head = (
        "| policy | episodes | tries | success (GN = 1) [95 % CI] | GN = 0 | GN >= 2 "
        "| failures | mean return | s / try |"
    )
    rows = [head, "|" + "---|" * 9]
    for s in summaries:
        failures = ", ".join(f"{k} {v}" for k, v in sorted(s["failures"].items()))
        rows.append(
            f"| {s['policy']} | {s['episodes']} | {s['tries']} | {_pct(s['success'])} "
            f"| {_pct(s['gn_shares']['0'])} | {_pct(s['gn_shares']['2'])} | {failures} "
            f"| {s['mean_return']:.2f} | {s['wall_s_per_try']:.1f} |"
        )
    return "\n".join(rows)


def _pct(i: dict) -> str:
    if not i["count"] and np.isnan(i["rate"]):
        return "-"
    return f"{100 * i['rate']:.0f} % [{100 * i['low']:.0f}, {100 * i['high']:.0f}]"


# -- policies ------------------------------------------------------------------------------------
def make_policy(name: str, env: gym.Env, seed: int) -> Policy:
    """``"random"`` or any registered planner name."""
    from towelsim.envs import PlannerPolicy, RandomPolicy

    if name == "random":
        return RandomPolicy(env.action_space, seed=seed)
    return PlannerPolicy(name, config=env.unwrapped.cfg)


class AgentObservation(gym.ObservationWrapper):
    """What the RL agent sees: the depth image block-median decimated by ``factor``."""

    def __init__(self, env: gym.Env, factor: int = 16):
        super().__init__(env)
        from towelsim.envs.observations import decimate

        self._decimate = decimate
        self.factor = factor
        h, w = env.observation_space["depth"].shape
        high = env.observation_space["depth"].high.max()
        self.observation_space = gym.spaces.Box(
            0.0, high, shape=(h // factor, w // factor), dtype=np.float32
        )

    def observation(self, observation: dict) -> np.ndarray:
        return self._decimate(observation["depth"], self.factor)


def import_sb3():
    """Import Stable-Baselines3 (and torch), or exit with how to install it.

    Import it before building environments: importing torch's triton into a process
    that already holds MuJoCo's renderers and worker threads has crashed (segfault in
    ``triton/knobs.py``, seen under pytest)."""
    try:
        import stable_baselines3
        import torch
    except ImportError as err:
        raise SystemExit("--train-steps needs the [rl] extra: pip install 'towelsim[rl]'") from err
    torch.set_num_threads(1)
    return stable_baselines3


def train_agent(env: gym.Env, steps: int, seed: int):
    """A PPO agent (Stable-Baselines3, MLP policy) trained for ``steps`` pick tries."""
    PPO = import_sb3().PPO
    n_steps = max(8, min(64, steps))
    model = PPO(
        "MlpPolicy",
        _TrainSeeds(AgentObservation(env), seed + TRAIN_SEED_OFFSET),
        n_steps=n_steps,
        batch_size=n_steps,
        n_epochs=4,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    model.learn(total_timesteps=steps)
    return model


class _TrainSeeds(gym.Wrapper):
    """Shifts every reset seed by ``offset`` and seeds the first reset (SB3 may reset
    without one), so training piles are reproducible and never the evaluation piles."""

    def __init__(self, env: gym.Env, offset: int):
        super().__init__(env)
        self.offset = offset
        self._seeded = False

    def reset(self, *, seed=None, options=None):
        if seed is None and not self._seeded:
            seed = 0
        self._seeded = True
        seed = None if seed is None else seed + self.offset
        return self.env.reset(seed=seed, options=options)


def agent_policy(model, factor: int = 16) -> Policy:
    from towelsim.envs.observations import decimate

    def act(obs: dict, info: dict) -> np.ndarray:
        action, _ = model.predict(decimate(obs["depth"], factor), deterministic=True)
        return np.asarray(action, dtype=np.float32)

    return act


# -- command line ----------------------------------------------------------------------------------
def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="towelsim/TowelPickTable-v0")
    p.add_argument("--towel", default=None, help="towel kind (default: the id's)")
    p.add_argument("--num-towels", type=int, default=2)
    p.add_argument("--max-tries", type=int, default=None)
    p.add_argument("--decimation", type=int, default=1, help="of the observed depth")
    p.add_argument("--preset", default=None, help="physics preset (default: towelsim's)")
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policies", nargs="+", default=list(DEFAULT_POLICIES))
    p.add_argument("--train-steps", type=int, default=0, help="PPO budget in tries (0: none)")
    p.add_argument("--pile-cache", type=Path, default=None)
    p.add_argument("--out", type=Path, default=None, help="write results.json and results.md")
    return p.parse_args(argv)


def env_kwargs(args: argparse.Namespace) -> dict:
    kwargs = {"num_towels": args.num_towels, "max_tries": args.max_tries, "preset": args.preset}
    kwargs["decimation"] = args.decimation
    if args.towel:
        kwargs["towel"] = args.towel
    if args.pile_cache:
        kwargs["pile_cache"] = str(args.pile_cache)
    return kwargs


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.train_steps:
        import_sb3()
    gym.register_envs(towelsim)
    env = gym.make(args.env, **env_kwargs(args))
    seeds = [args.seed + e for e in range(args.episodes)]
    summaries, records = [], {}
    policies = {name: make_policy(name, env, args.seed) for name in args.policies}
    if args.train_steps:
        t0 = time.perf_counter()
        model = train_agent(env, args.train_steps, args.seed)
        print(f"trained PPO for {args.train_steps} tries in {time.perf_counter() - t0:.0f} s")
        policies[f"ppo ({args.train_steps} tries)"] = agent_policy(model)
    for name, policy in policies.items():
        records[name] = run_episodes(env, policy, seeds)
        summaries.append(summarize(name, records[name]))
        print(format_table(summaries[-1:]).splitlines()[-1], flush=True)
    table = format_table(summaries)
    print(table)
    if args.out:
        _write(args, summaries, records, table, preset=env.unwrapped.preset.name)
    env.close()
    return 0


def _write(args, summaries, records, table, preset: str) -> None:
    import platform

    import mujoco

    args.out.mkdir(parents=True, exist_ok=True)
    config = {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}
    config.update(
        physics_preset=preset,
        mujoco=mujoco.__version__,
        machine=platform.processor() or platform.machine(),
        date_utc=time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
    )
    doc = {"config": config, "summaries": summaries, "tries": records}
    (args.out / "results.json").write_text(json.dumps(doc, indent=1) + "\n")
    (args.out / "results.md").write_text(table + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
