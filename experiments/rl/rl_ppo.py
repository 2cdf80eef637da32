"""PPO on the towel-picking environment: training that resumes from checkpoints, and its
learning curve.

The agent is Stable-Baselines3's PPO with an MLP policy on the depth image block-median
decimated by 16 (30 x 53 at 848 x 480; :class:`AgentObservation`), acting ``(u, v, w)``.
Training piles come from a pool of seeded piles (:data:`TRAIN_PILE_BASE` + ``i``, cycled;
with a pile cache each is dropped and settled once), never the evaluation piles, which
``env.reset(seed=e)`` draws as 31-bit seeds. Episode ``i`` of the training stream is pile
``i mod pool`` with camera seed ``TRAIN_PILE_BASE + i``, so the stream is a function of the
seed and its position, whatever process runs it.

A run lives in one folder (``OUT/ppo``): ``model.zip`` (the policy, its optimiser and its
step count), ``state.json`` (tries and steps done, where each environment is in the
training stream, wall seconds, the settings) and ``curve.jsonl`` (one row per evaluation
point: success of the deterministic policy on ``curve_episodes`` held-out piles). Every
``eval_every`` tries the model is saved and evaluated; a run stopped at any time (Ctrl-C,
``--stop-after``) resumes from the last save with the same settings. What is lost on a
resume is the rollout in progress, and the episode each environment was in: it restarts
on the next pile of its stream. A try is a step that executed a grasp (a grasp rejected as
unreachable, ``info["rejected"]``, is a step but not a try).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

from towelsim.errors import ConfigError

#: training pile seeds are this plus the pile's index in the pool
TRAIN_PILE_BASE = 1_000_000
#: the learning curve's piles: ``env.reset(seed=CURVE_SEED_BASE + e)``
CURVE_SEED_BASE = 500_000
MODEL, STATE, CURVE = "model.zip", "state.json", "curve.jsonl"


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """How PPO is trained.

    Attributes:
        tries: the training budget, in tries (steps that executed a grasp).
        pool: training piles, cycled.
        n_envs: environments stepped together (processes when more than one).
        eval_every: tries between saves and learning-curve points (rounded up to whole
            rollouts of ``n_steps * n_envs`` steps).
        curve_episodes: held-out piles of each learning-curve point.
        seed: seed of the policy's initialisation and sampling.
        factor: depth decimation of the agent's observation.
        n_steps, batch_size, n_epochs, learning_rate, ent_coef: PPO's
            (Stable-Baselines3 names); the rest are its defaults.
    """

    tries: int = 2000
    pool: int = 200
    n_envs: int = 1
    eval_every: int = 256
    curve_episodes: int = 10
    seed: int = 0
    factor: int = 16
    n_steps: int = 64
    batch_size: int = 64
    n_epochs: int = 4
    learning_rate: float = 3e-4
    ent_coef: float = 0.01

    def validate(self) -> None:
        counts = (self.tries, self.pool, self.n_envs, self.eval_every, self.n_steps)
        if min(counts) < 1 or self.curve_episodes < 0 or self.factor < 1:
            raise ConfigError(f"PPO training settings must be positive, got {self}")
        if (self.n_steps * self.n_envs) % self.batch_size:
            raise ConfigError("batch_size must divide n_steps * n_envs")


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


class TrainingPiles(gym.Wrapper):
    """Resets onto the training stream: episode ``next`` is pile ``next mod pool``, and
    the environment's generator (camera noise) is seeded with the episode's own number.
    Environment ``k`` of ``n`` takes episodes ``k, k + n, ...``; counts the tries."""

    def __init__(self, env: gym.Env, pool: int, start: int, stride: int):
        super().__init__(env)
        self.pool, self.next, self.stride = pool, start, stride
        self.tries = 0

    def reset(self, *, seed=None, options=None):
        episode = self.next
        self.next += self.stride
        options = {**(options or {}), "pile_seed": TRAIN_PILE_BASE + episode % self.pool}
        return self.env.reset(seed=TRAIN_PILE_BASE + episode, options=options)

    def step(self, action):
        result = self.env.step(action)
        self.tries += not result[4].get("rejected", False)
        return result


def import_sb3():
    """Import Stable-Baselines3 (and torch), or exit with how to install it.

    Import it before building environments: importing torch's triton into a process
    that already holds MuJoCo's renderers and worker threads has crashed (segfault in
    ``triton/knobs.py``, seen under pytest)."""
    try:
        import stable_baselines3
        import torch
    except ImportError as err:
        raise SystemExit("PPO needs the [rl] extra: pip install 'towelsim[rl]'") from err
    torch.set_num_threads(1)
    return stable_baselines3


def agent_policy(model, factor: int = 16) -> Callable[[dict, dict], np.ndarray]:
    """A trained model as a policy of ``rl_compare`` (deterministic actions)."""
    from towelsim.envs.observations import decimate

    def act(obs: dict, info: dict) -> np.ndarray:
        action, _ = model.predict(decimate(obs["depth"], factor), deterministic=True)
        return np.asarray(action, dtype=np.float32)

    return act


def _make_training_env(make_env: Callable[[], gym.Env], cfg: TrainConfig, start: int):
    def build():
        import towelsim

        gym.register_envs(towelsim)
        env = AgentObservation(make_env(), cfg.factor)
        return TrainingPiles(env, cfg.pool, start, cfg.n_envs)

    return build


def _vec_env(make_env, cfg: TrainConfig, starts: list[int]):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    builders = [_make_training_env(make_env, cfg, s) for s in starts]
    if cfg.n_envs == 1:
        return DummyVecEnv(builders)
    return SubprocVecEnv(builders, start_method="spawn")


def read_state(folder: Path) -> dict | None:
    path = Path(folder) / STATE
    return json.loads(path.read_text()) if path.exists() else None


def read_curve(folder: Path) -> list[dict]:
    path = Path(folder) / CURVE
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def train(
    cfg: TrainConfig,
    folder: Path,
    make_env: Callable[[], gym.Env],
    curve_policy_eval: Callable[[object], dict] | None = None,
    deadline: float | None = None,
    log: Callable[[str], None] = print,
    env_settings: dict | None = None,
):
    """Train (or resume training) until ``cfg.tries`` tries or ``deadline`` (a
    ``time.time()`` value, as ``towelsim.commands.deadline`` gives); returns ``(model, state)``.

    ``make_env()`` builds one environment (``gym.make(...)``); ``curve_policy_eval(model)``
    evaluates the model on the learning curve's piles and returns
    ``{"tries": int, "successes": int, ...}``; it is called at every save point and
    once before the first training step. ``env_settings`` (what ``make_env`` builds:
    the id and its options) is part of the run's settings: a resume must match them.
    """
    sb3 = import_sb3()
    cfg.validate()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    settings = {**dataclasses.asdict(cfg), "env": json.loads(json.dumps(env_settings))}
    state = read_state(folder)
    check_resume(folder, state, settings, "PPO training")
    if state is None:
        state = {"settings": settings, "tries": 0, "steps": 0, "wall_s": 0.0}
        state["next_episode"] = list(range(cfg.n_envs))
    state["settings"] = settings
    venv = _vec_env(make_env, cfg, state["next_episode"])
    model_path = folder / MODEL
    if model_path.exists():
        model = sb3.PPO.load(model_path, env=venv, device="cpu")
    else:
        model = sb3.PPO(
            "MlpPolicy",
            venv,
            n_steps=cfg.n_steps,
            batch_size=cfg.batch_size,
            n_epochs=cfg.n_epochs,
            learning_rate=cfg.learning_rate,
            ent_coef=cfg.ent_coef,
            seed=cfg.seed,
            device="cpu",
            verbose=0,
        )
    if not read_curve(folder) and curve_policy_eval is not None:
        curve_point(folder, state, curve_policy_eval(model), 0.0)
    try:
        while state["tries"] < cfg.tries:
            if deadline is not None and time.time() >= deadline:
                log(f"PPO: stopped by --stop-after at {state['tries']} tries; run again to go on")
                break
            t0 = time.perf_counter()
            steps = min(cfg.eval_every, cfg.tries - state["tries"])
            model.learn(total_timesteps=steps, reset_num_timesteps=False, progress_bar=False)
            wall = time.perf_counter() - t0
            done = sum(venv.get_attr("tries"))
            state["tries"] += done
            venv.set_attr("tries", 0)
            state["steps"] = int(model.num_timesteps)
            state["next_episode"] = [int(v) for v in venv.get_attr("next")]
            state["wall_s"] = round(state["wall_s"] + wall, 1)
            _save(model, state, folder)
            rate = done / wall if wall > 0 else 0.0
            log(f"PPO: {state['tries']}/{cfg.tries} tries, {rate:.2f} tries/s")
            if curve_policy_eval is not None:
                curve_point(folder, state, curve_policy_eval(model), rate)
    finally:
        venv.close()
    return model, state


def check_resume(folder: Path, state: dict | None, settings: dict, what: str) -> None:
    """Refuse to resume a training ``state`` made with other ``settings``: a larger
    budget (``tries``) goes on with the same run, and where the piles are cached
    (``env.pile_cache``) changes no pile; anything else would mix two runs."""
    if state is None:
        return

    def norm(s: dict) -> dict:
        env = {k: v for k, v in (s.get("env") or {}).items() if k != "pile_cache"}
        return {**{k: v for k, v in s.items() if k != "tries"}, "env": env}

    saved, now = norm(state.get("settings", {})), norm(settings)
    changed = sorted(k for k in now.keys() | saved.keys() if saved.get(k) != now.get(k))
    if changed:
        raise ConfigError(
            f"{folder} holds {what} with other settings ({', '.join(changed)}); resume it "
            "with the same settings or choose another --out"
        )


def _save(model, state: dict, folder: Path) -> None:
    """The model, then the state that says how far it got (each replaced atomically)."""
    tmp = folder / "model.tmp.zip"
    model.save(tmp)
    os.replace(tmp, folder / MODEL)
    text = json.dumps(state, indent=1) + "\n"
    (folder / "state.tmp.json").write_text(text)
    os.replace(folder / "state.tmp.json", folder / STATE)


def curve_point(folder: Path, state: dict, result: dict, rate: float | None = None) -> None:
    """Append a learning-curve row (``result`` at the state's tries) to ``curve.jsonl``."""
    row = {"train_tries": state["tries"], "train_steps": state["steps"], **result}
    if rate is not None:
        row["train_tries_per_s"] = round(rate, 3)
    with open(folder / CURVE, "a") as f:
        f.write(json.dumps(row) + "\n")


def curve_figure(curves: dict[str, list[dict]], baselines: dict[str, dict], path: Path) -> Path:
    """Success of each learned policy against its training tries on the curve's piles
    (Wilson 95 % bars), with the final evaluation's other policies as horizontal bands."""
    from towelsim.reporting.figures import _pyplot, _save
    from towelsim.reporting.stats import wilson

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    learned = iter(["tab:blue", "tab:red", "tab:brown", "tab:pink"])
    for name, curve in curves.items():
        x = [r["train_tries"] for r in curve]
        w = [wilson(r["successes"], r["tries"]) for r in curve]
        y = [100 * i.estimate for i in w]
        err = [[100 * (i.estimate - i.low) for i in w], [100 * (i.high - i.estimate) for i in w]]
        colour = next(learned)
        ax.errorbar(
            x, y, yerr=err, marker="o", capsize=3, color=colour, label=f"{name} (curve piles)"
        )
    colours = iter(["tab:grey", "tab:orange", "tab:green", "tab:purple", "tab:olive"])
    for name, b in baselines.items():
        i = wilson(b["successes"], b["tries"])
        colour = next(colours)
        ax.axhspan(100 * i.low, 100 * i.high, color=colour, alpha=0.15)
        ax.axhline(100 * i.estimate, color=colour, lw=1, label=f"{name} (evaluation)")
    ax.set_xlabel("training tries")
    ax.set_ylabel("success, GN = 1 (%)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)
