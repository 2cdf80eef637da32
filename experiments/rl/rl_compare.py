"""Planners, random grasps and an RL agent on the same environment, scored the same way.

Every policy runs the same episodes (episode ``e`` is ``env.reset(seed=seed + e)``, so the
same piles for everyone; with ``--pile-cache`` each pile is dropped and settled once) with
one loop, :func:`run_episodes`, and the same table: tries, success rate (GN = 1) and the
GN = 0 / 1 / >= 2 shares with Wilson 95 % intervals (``towelsim.reporting.stats.wilson``), failure
classes, mean return per episode.

With ``--train-tries N`` and the optional ``[rl]`` extra (``pip install towelsim[rl]``:
Stable-Baselines3) a PPO agent is trained for ``N`` pick tries on a pool of training piles
(``towelsim.experiments.rl.rl_ppo``: checkpointed in ``OUT/ppo`` every ``--eval-every``
tries, where a learning-curve point is measured on held-out piles; the same command
resumes a stopped run, ``--stop-after`` stops it with exit status 3) and evaluated like the
rest as ``ppo``. It sees the depth image block-median decimated to 30 x 53. With
``--graspmap-tries N`` (PyTorch) a grasp-quality map (``towelsim.experiments.rl.rl_graspmap``)
learns online from ``N`` of its own tries on the same training piles, checkpointed in
``OUT/graspmap``, and is evaluated as ``graspmap``. Each policy's evaluation is kept in
``OUT/eval/NAME.json`` and read back by a later run with the same environment settings,
seeds and (for a learned policy) training tries.

``OUT/results.json`` holds ``train_tries``, ``eval_episodes`` and, per policy, ``tries``,
``successes``, the GN = 0 and GN >= 2 counts and the Wilson interval; the paired
differences by pile; the learning curve; ``OUT/curve.png`` draws it, ``OUT/tries.jsonl.gz``
has every evaluation try.

Usage::

    MUJOCO_GL=egl python -m towelsim.experiments.rl.rl_compare --episodes 5 --num-towels 2 \\
        --pile-cache out/piles --out out/rl_compare [--train-tries 2000]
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


# -- command line ----------------------------------------------------------------------------------
def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from towelsim.commands import add_stop_after

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="towelsim/TowelPickTable-v0")
    p.add_argument("--towel", default=None, help="towel kind (default: the id's)")
    p.add_argument("--num-towels", type=int, default=2)
    p.add_argument("--max-tries", type=int, default=None)
    p.add_argument("--decimation", type=int, default=1, help="of the observed depth")
    p.add_argument("--preset", default=None, help="physics preset (default: towelsim's)")
    p.add_argument("--episodes", type=int, default=5, help="held-out evaluation piles")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policies", nargs="*", default=list(DEFAULT_POLICIES), help="untrained ones")
    p.add_argument(
        "--train-tries",
        "--train-steps",
        dest="train_tries",
        type=int,
        default=0,
        help="PPO budget in tries (0: no PPO); resumes from OUT/ppo",
    )
    p.add_argument(
        "--graspmap-tries",
        type=int,
        default=0,
        help="budget of the learned grasp-quality map in tries (0: none); resumes from "
        "OUT/graspmap",
    )
    p.add_argument("--n-envs", type=int, default=1, help="PPO's environments (processes if > 1)")
    p.add_argument("--eval-every", type=int, default=256, help="tries between curve points")
    p.add_argument("--curve-episodes", type=int, default=10, help="piles of each curve point")
    p.add_argument("--pool", type=int, default=200, help="training piles, cycled")
    p.add_argument("--pile-cache", type=Path, default=None)
    p.add_argument("--out", type=Path, default=None, help="results.json, results.md, the PPO run")
    add_stop_after(p)
    return p.parse_args(argv)


def env_kwargs(args: argparse.Namespace) -> dict:
    kwargs = {"num_towels": args.num_towels, "max_tries": args.max_tries, "preset": args.preset}
    kwargs["decimation"] = args.decimation
    if args.towel:
        kwargs["towel"] = args.towel
    if args.pile_cache:
        kwargs["pile_cache"] = str(args.pile_cache)
    return kwargs


def env_settings(args: argparse.Namespace) -> dict:
    """What a learned policy's training and every evaluation depend on: the id and its
    options, but the pile cache's place (a cached pile is the pile built again)."""
    kwargs = {k: v for k, v in env_kwargs(args).items() if k != "pile_cache"}
    return {"id": args.env, **kwargs}


def train_config(args: argparse.Namespace):
    from towelsim.experiments.rl.rl_ppo import TrainConfig

    return TrainConfig(
        tries=args.train_tries,
        pool=args.pool,
        n_envs=args.n_envs,
        eval_every=args.eval_every,
        curve_episodes=args.curve_episodes,
        seed=args.seed,
    )


def main(argv: list[str] | None = None) -> int:
    from towelsim.commands import deadline

    args = parse_args(argv)
    if (args.train_tries or args.graspmap_tries) and args.out is None:
        raise SystemExit("training needs --out (the learned policies are checkpointed there)")
    if args.train_tries:
        from towelsim.experiments.rl import rl_ppo

        rl_ppo.import_sb3()
        train_config(args).validate()
    gym.register_envs(towelsim)
    env = gym.make(args.env, **env_kwargs(args))
    seeds = [args.seed + e for e in range(args.episodes)]
    policies = {name: make_policy(name, env, args.seed) for name in args.policies}
    training, stop_at = {}, deadline(args.stop_after)
    if args.train_tries:
        model, training["ppo"] = _train(args, env, stop_at)
        policies["ppo"] = rl_ppo.agent_policy(model)
    if args.graspmap_tries:
        policies["graspmap"], training["graspmap"] = _train_graspmap(args, env, stop_at)
    budgets = {"ppo": args.train_tries, "graspmap": args.graspmap_tries}
    if any(state["tries"] < budgets[name] for name, state in training.items()):
        env.close()
        return 3  # stopped by --stop-after: the same command resumes
    summaries, records = [], {}
    for name, policy in policies.items():
        trained = training.get(name, {}).get("tries", 0)
        run = lambda p=policy: run_episodes(env, p, seeds)  # noqa: E731
        records[name] = _evaluated(args, name, trained, run)
        summaries.append(summarize(name, records[name]))
        print(format_table(summaries[-1:]).splitlines()[-1], flush=True)
    table = format_table(summaries)
    print(table)
    if args.out:
        _write(args, summaries, records, table, env.unwrapped.preset.name, training or None)
    env.close()
    return 0


def _evaluated(args, name: str, trained: int, run: Callable[[], list[dict]]) -> list[dict]:
    """A policy's evaluation tries, from ``OUT/eval/NAME.json`` when that holds the same
    evaluation (environment, seeds, and for a learned policy its training tries), else
    run and kept there: a second run with one more policy evaluates only that one."""
    key = {"env": env_settings(args), "episodes": args.episodes}
    key.update(seed=args.seed, policy=name, train_tries=trained)
    key = json.loads(json.dumps(key))
    path = None if args.out is None else args.out / "eval" / f"{name}.json"
    if path is not None and path.exists():
        saved = json.loads(path.read_text())
        saved["key"]["env"].pop("pile_cache", None)  # where piles are cached changes none
        if saved["key"] == key:
            print(f"{name}: evaluation read from {path}")
            return saved["tries"]
    rows = run()
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"key": key, "tries": rows}) + "\n")
    return rows


def _train(args, env: gym.Env, stop_at: float | None):
    """PPO trained (or resumed) in ``OUT/ppo``, with a learning-curve point every
    ``--eval-every`` tries on ``--curve-episodes`` held-out piles (their own seeds)."""
    from towelsim.experiments.rl import rl_ppo

    kwargs = env_kwargs(args)
    curve = _curve(env, args)
    return rl_ppo.train(
        train_config(args),
        args.out / "ppo",
        lambda: gym.make(args.env, **kwargs),
        curve_policy_eval=None if curve is None else lambda m: curve(rl_ppo.agent_policy(m)),
        deadline=stop_at,
        env_settings=env_settings(args),
    )


def _train_graspmap(args, env: gym.Env, stop_at: float | None):
    """The grasp-quality map (``rl_graspmap``) learned (or resumed) in ``OUT/graspmap`` on
    the same training piles as PPO, in this process's environment."""
    from towelsim.experiments.rl import rl_graspmap

    cfg = rl_graspmap.GraspMapConfig(
        tries=args.graspmap_tries,
        pool=args.pool,
        eval_every=args.eval_every,
        curve_episodes=args.curve_episodes,
        seed=args.seed,
    )
    policy, state = rl_graspmap.train(
        cfg,
        args.out / "graspmap",
        env,
        curve_policy_eval=_curve(env, args),
        deadline=stop_at,
        env_settings=env_settings(args),
    )
    return policy, state


def _curve(env: gym.Env, args) -> Callable[[Policy], dict] | None:
    """A learning-curve point: a policy on ``--curve-episodes`` held-out piles of their own
    seeds (``rl_ppo.CURVE_SEED_BASE + e``)."""
    from towelsim.experiments.rl import rl_ppo

    if not args.curve_episodes:
        return None
    seeds = [rl_ppo.CURVE_SEED_BASE + e for e in range(args.curve_episodes)]

    def curve(policy: Policy) -> dict:
        t0 = time.perf_counter()
        counts = gn_counts(run_episodes(env, policy, seeds))
        return {
            "episodes": len(seeds),
            "tries": counts.tries,
            "successes": counts.gn1,
            "gn_counts": list(counts.as_tuple()),
            "wall_s": round(time.perf_counter() - t0, 1),
        }

    return curve


def paired(records: dict[str, list[dict]], base: str = "random") -> dict:
    """Success-rate differences of every policy against every other, paired by pile
    (``towelsim.reporting.stats.paired_difference``)."""
    from towelsim.reporting.stats import paired_difference

    names = list(records)
    seeds = sorted({r["seed"] for rows in records.values() for r in rows})

    def per_pile(name):
        rows = records[name]
        succ = [sum(r["gn"] == 1 for r in rows if r["seed"] == s) for s in seeds]
        tries = [sum(1 for r in rows if r["seed"] == s) for s in seeds]
        return succ, tries

    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            (sa, na), (sb, nb) = per_pile(a), per_pile(b)
            keep = [k for k in range(len(seeds)) if na[k] and nb[k]]
            pick = [[v[k] for k in keep] for v in (sa, na, sb, nb)]
            d = paired_difference(*pick) if keep else None
            out[f"{b} - {a}"] = (
                None if d is None else {"diff": d.estimate, "low": d.low, "high": d.high}
            )
    return out


def _write(args, summaries, records, table, preset: str, training: dict | None) -> None:
    import gzip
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
    policies = {}
    for s in summaries:
        shares = s["gn_shares"]
        policies[s["policy"]] = {
            "tries": s["tries"],
            "successes": s["success"]["count"],
            "gn0": shares["0"]["count"],
            "gn2_or_more": shares["2"]["count"],
            "success": s["success"],
            "failures": s["failures"],
            "wall_s_per_try": s["wall_s_per_try"],
        }
    training = training or {}
    doc = {
        "train_tries": int(training.get("ppo", {}).get("tries", 0)),
        "eval_episodes": args.episodes,
        "policies": policies,
        "paired_differences": paired(records),
        "summaries": summaries,
        "config": config,
    }
    if training:
        from towelsim.experiments.rl import rl_ppo

        curves = {name: rl_ppo.read_curve(args.out / name) for name in training}
        doc["training"] = {
            name: {k: v for k, v in state.items() if k not in ("next_episode", "settings")}
            | {"settings": state.get("settings")}
            for name, state in training.items()
        }
        doc["curves"] = curves
        baselines = {k: v for k, v in policies.items() if k not in curves}
        rl_ppo.curve_figure(curves, baselines, args.out / "curve.png")
    from towelsim.reporting.mesh import heading_lines, mesh_record

    doc["mesh"] = mesh_record(preset)
    (args.out / "results.json").write_text(json.dumps(doc, indent=1) + "\n")
    (args.out / "results.md").write_text("\n".join([*heading_lines(doc["mesh"]), table]) + "\n")
    with gzip.open(args.out / "tries.jsonl.gz", "wt") as f:
        for name, rows in records.items():
            for r in rows:
                f.write(json.dumps({"policy": name, **r}) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
