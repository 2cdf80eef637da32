"""A learned grasp-quality map: per-pixel success from the depth image, learned online
from the environment's own tries.

The learned baseline picking from images usually takes (affordance maps, Zeng et al.
2018; Transporter networks, Zeng et al. 2020): a fully convolutional network maps the
depth image to a score per pixel, the grasp goes to the best pixel, and the network is
trained on what each executed grasp did: binary cross-entropy on the score at the pixel
grasped, 1 for GN = 1, 0 otherwise (GN >= 2 too). Every try teaches about one pixel of
one image, where PPO learns one action from the image as a whole.

* **Input**: the depth image block-median decimated by ``factor`` (8: 60 x 106 at 848 x
  480), as height above the image's median depth in 5 cm units (0 where there is no
  depth), and the valid-depth mask.
* **Policy**: the highest-scoring pixel with depth whose point lies in the ROI's
  footprint (from ``info["view"]``, as a planner's ROI); while training, with probability
  ``epsilon`` (1 to ``epsilon_end`` over ``epsilon_tries``) a uniformly drawn such pixel.
  The fingers close along the camera x axis (``w = 0``), as the highest-point baseline's.
* **Training**: on the pool of training piles of :mod:`rl_ppo` (never the evaluation
  piles); every ``update_every`` tries ``epochs`` passes over every try so far (Adam,
  positives weighted by the negatives-to-positives ratio, at most 20). A try's loss needs
  the score of one cell, which depends only on the :data:`FIELD` cells around it (the
  network's receptive field), so it is computed on that patch: a tenth of the image's
  cost (the whole image took 0.3 s a try per pass on one core).

A run lives in ``OUT/graspmap``: ``model.pt`` (network and optimiser), ``data.npz`` (the
tries' inputs, pixels and labels), ``state.json`` and ``curve.jsonl``, written every
``eval_every`` tries, from which the same command resumes (the episode in progress is
lost; the stream goes on with the next pile).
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

from .rl_ppo import STATE, TRAIN_PILE_BASE, check_resume, curve_point, read_curve, read_state

MODEL, DATA = "model.pt", "data.npz"
HEIGHT_UNIT = 0.05
#: receptive-field radius of :func:`make_net`, cells (2 + 4 + 8 from its three 5 x 5 layers)
FIELD = 14


@dataclasses.dataclass(frozen=True)
class GraspMapConfig:
    """How the grasp-quality map is learned (see the module docstring)."""

    tries: int = 2000
    pool: int = 200
    factor: int = 8
    update_every: int = 64
    epochs: int = 2
    batch_size: int = 64
    learning_rate: float = 1e-3
    epsilon_end: float = 0.1
    epsilon_tries: int = 1000
    eval_every: int = 256
    curve_episodes: int = 10
    seed: int = 0

    def validate(self) -> None:
        counts = (self.tries, self.pool, self.factor, self.update_every, self.epochs)
        if min(*counts, self.batch_size, self.eval_every, self.epsilon_tries) < 1:
            raise ConfigError(f"grasp-map settings must be positive, got {self}")
        if not 0 <= self.epsilon_end <= 1 or self.curve_episodes < 0:
            raise ConfigError("epsilon_end must be in [0, 1] and curve_episodes >= 0")


def features(depth: np.ndarray, factor: int) -> np.ndarray:
    """``(2, h, w)`` float32: height above the median depth (5 cm units), valid mask."""
    from towelsim.envs.observations import decimate

    d = decimate(depth, factor)
    valid = d > 0
    if not valid.any():
        return np.zeros((2, *d.shape), np.float32)
    height = np.where(valid, (np.median(d[valid]) - d) / HEIGHT_UNIT, 0.0)
    return np.stack([height, valid]).astype(np.float32)


def candidate_mask(depth: np.ndarray, view: dict, factor: int) -> np.ndarray:
    """Cells of the decimated image with depth whose point is in the ROI's footprint."""
    from towelsim.envs.actions import ViewGeometry, deproject, footprint_mask
    from towelsim.envs.observations import decimate

    geometry = ViewGeometry.from_dict(view)
    d = decimate(depth, factor)
    rows, cols = np.indices(d.shape)
    u, v = cols * factor + (factor - 1) / 2, rows * factor + (factor - 1) / 2
    return footprint_mask(geometry.roi, deproject(geometry, u, v, d)) & (d > 0)


def cell_action(cell: tuple[int, int], shape: tuple[int, int], factor: int) -> np.ndarray:
    """The action ``(u, v, w = 0)`` at the centre of decimated cell ``(row, col)`` of a
    full-resolution image of ``shape`` (height, width)."""
    height, width = shape
    row, col = cell
    u, v = col * factor + (factor - 1) / 2, row * factor + (factor - 1) / 2
    return np.array([2 * u / (width - 1) - 1, 2 * v / (height - 1) - 1, 0.0], np.float32)


def make_net(seed: int):
    """A small fully convolutional network: 2 channels in, one logit per cell out (its
    receptive field: :data:`FIELD` cells each way)."""
    import torch

    torch.manual_seed(seed)
    nn = torch.nn

    class MapNet(nn.Module):
        def __init__(self):
            super().__init__()
            self.hidden = nn.ModuleList(
                [
                    nn.Conv2d(2, 16, 5, padding=2),
                    nn.Conv2d(16, 16, 5, padding=4, dilation=2),
                    nn.Conv2d(16, 16, 5, padding=8, dilation=4),
                ]
            )
            self.out = nn.Conv2d(16, 1, 1)

        def forward(self, x, inside=None):
            """``inside`` (patches): 1 on the image's cells, 0 beyond, where the whole
            image's layers see zero padding: masked, a patch's centre is exact."""
            for conv in self.hidden:
                x = torch.relu(conv(x))
                if inside is not None:
                    x = x * inside
            return self.out(x)

    return MapNet()


def patches(x: np.ndarray, rows: np.ndarray, cols: np.ndarray):
    """``(patch, inside)``: each image's ``(2 FIELD + 1)^2`` cells around its ``(row,
    col)`` (zero beyond the image), and the mask of those on the image."""
    n, c, h, w = x.shape
    padded = np.zeros((n, c + 1, h + 2 * FIELD, w + 2 * FIELD), np.float32)
    padded[:, :c, FIELD : FIELD + h, FIELD : FIELD + w] = x
    padded[:, c, FIELD : FIELD + h, FIELD : FIELD + w] = 1.0
    size = 2 * FIELD + 1
    out = np.empty((n, c + 1, size, size), np.float32)
    for i, (r, col) in enumerate(zip(rows, cols, strict=True)):
        out[i] = padded[i, :, r : r + size, col : col + size]
    return out[:, :c], out[:, c:]


class GraspMapPolicy:
    """The map as a policy: ``policy(obs, info) -> action``; ``epsilon`` explores. Its
    actions are the three numbers ``(u, v, w)`` (an environment without ``action_width``)."""

    def __init__(self, net, factor: int, epsilon: float = 0.0, rng=None):
        self.net, self.factor, self.epsilon = net, factor, epsilon
        self.rng = rng or np.random.default_rng(0)
        self.last: tuple[np.ndarray, tuple[int, int]] | None = None

    def scores(self, x: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            return self.net(torch.from_numpy(x[None]))[0, 0].numpy()

    def __call__(self, obs: dict, info: dict) -> np.ndarray:
        from towelsim.envs.config import TowelPickConfig
        from towelsim.envs.policies import no_grasp_action

        depth = obs["depth"]
        x = features(depth, self.factor)
        allowed = candidate_mask(depth, info["view"], self.factor)
        if not allowed.any():
            self.last = None
            return no_grasp_action(TowelPickConfig(action_width=False))
        if self.rng.random() < self.epsilon:
            cells = np.argwhere(allowed)
            cell = tuple(cells[self.rng.integers(len(cells))])
        else:
            s = np.where(allowed, self.scores(x), -np.inf)
            cell = np.unravel_index(int(np.argmax(s)), s.shape)
        cell = (int(cell[0]), int(cell[1]))
        self.last = (x, cell)
        return cell_action(cell, depth.shape, self.factor)


def fit(net, optimizer, data: dict, cfg: GraspMapConfig, rng) -> float:
    """``cfg.epochs`` passes of weighted BCE on the logit at each try's cell (computed on
    the cell's patch, :func:`patches`: the same logit); mean loss."""
    import torch

    rows, cols = np.asarray(data["row"], np.int64), np.asarray(data["col"], np.int64)
    x, inside = (
        torch.from_numpy(a) for a in patches(np.asarray(data["x"], np.float32), rows, cols)
    )
    y = torch.from_numpy(np.asarray(data["y"], np.float32))
    positives = float(y.sum())
    weight = min(20.0, (len(y) - positives) / positives) if positives else 1.0
    loss_fn = torch.nn.BCEWithLogitsLoss(pos_weight=torch.tensor(weight))
    losses = []
    for _ in range(cfg.epochs):
        order = torch.from_numpy(rng.permutation(len(y)))
        for start in range(0, len(y), cfg.batch_size):
            b = order[start : start + cfg.batch_size]
            logits = net(x[b], inside[b])[:, 0, FIELD, FIELD]
            loss = loss_fn(logits, y[b])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
    return float(np.mean(losses)) if losses else float("nan")


def train(
    cfg: GraspMapConfig,
    folder: Path,
    env: gym.Env,
    curve_policy_eval: Callable[[GraspMapPolicy], dict] | None = None,
    deadline: float | None = None,
    log: Callable[[str], None] = print,
    env_settings: dict | None = None,
):
    """Learn (or resume learning) the map on ``env`` for ``cfg.tries`` tries; returns
    ``(policy, state)``, the policy greedy. The arguments are those of
    :func:`rl_ppo.train` (one environment, in this process)."""
    import torch

    torch.set_num_threads(1)
    cfg.validate()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    settings = {**dataclasses.asdict(cfg), "env": json.loads(json.dumps(env_settings))}
    state = read_state(folder)
    check_resume(folder, state, settings, "grasp-map training")
    net = make_net(cfg.seed)
    optimizer = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate)
    data = {"x": [], "row": [], "col": [], "y": []}
    if state is None:
        state = {"tries": 0, "steps": 0, "episodes": 0, "wall_s": 0.0, "loss": None}
    else:
        saved = torch.load(folder / MODEL, weights_only=True)
        net.load_state_dict(saved["net"])
        optimizer.load_state_dict(saved["optimizer"])
        with np.load(folder / DATA) as f:
            data = {k: list(f[k]) for k in data}
    state["settings"] = settings
    if not read_curve(folder) and curve_policy_eval is not None:
        curve_point(folder, state, curve_policy_eval(GraspMapPolicy(net, cfg.factor)))
    next_save = (state["tries"] // cfg.eval_every + 1) * cfg.eval_every
    t0 = time.perf_counter()
    while state["tries"] < cfg.tries:
        if deadline is not None and time.time() >= deadline:
            _save(net, optimizer, data, state, folder)  # between episodes: nothing lost
            log(f"grasp map: stopped by --stop-after at {state['tries']} tries; run again to go on")
            break
        episode = state["episodes"]
        state["episodes"] += 1
        rng = np.random.default_rng([cfg.seed, episode])
        explore = GraspMapPolicy(net, cfg.factor, rng=rng)
        obs, info = env.reset(
            seed=TRAIN_PILE_BASE + episode,
            options={"pile_seed": TRAIN_PILE_BASE + episode % cfg.pool},
        )
        done = False
        while not done and state["tries"] < cfg.tries:
            explore.epsilon = max(
                cfg.epsilon_end, 1.0 - (1.0 - cfg.epsilon_end) * state["tries"] / cfg.epsilon_tries
            )
            action = explore(obs, info)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            state["steps"] += 1
            if info.get("rejected") or explore.last is None:
                continue
            x, (row, col) = explore.last
            data["x"].append(x.astype(np.float16))
            data["row"].append(row)
            data["col"].append(col)
            data["y"].append(float(info["gn"] == 1))
            state["tries"] += 1
            if state["tries"] % cfg.update_every == 0:
                state["loss"] = fit(net, optimizer, data, cfg, rng)
        # saved and evaluated between episodes (the curve's episodes reset the environment)
        if state["tries"] >= next_save or state["tries"] >= cfg.tries:
            state["wall_s"] = round(state["wall_s"] + time.perf_counter() - t0, 1)
            _save(net, optimizer, data, state, folder)
            log(
                f"grasp map: {state['tries']}/{cfg.tries} tries, "
                f"{int(sum(data['y']))} successes so far"
            )
            if curve_policy_eval is not None:
                curve_point(folder, state, curve_policy_eval(GraspMapPolicy(net, cfg.factor)))
            next_save = (state["tries"] // cfg.eval_every + 1) * cfg.eval_every
            t0 = time.perf_counter()
    return GraspMapPolicy(net, cfg.factor), state


def load_policy(folder: Path, cfg: GraspMapConfig) -> GraspMapPolicy:
    import torch

    net = make_net(cfg.seed)
    net.load_state_dict(torch.load(Path(folder) / MODEL, weights_only=True)["net"])
    return GraspMapPolicy(net, cfg.factor)


def _save(net, optimizer, data: dict, state: dict, folder: Path) -> None:
    import torch

    torch.save({"net": net.state_dict(), "optimizer": optimizer.state_dict()}, folder / "m.tmp")
    arrays = {k: np.asarray(v) for k, v in data.items()}
    np.savez_compressed(folder / "d.tmp.npz", **arrays)
    os.replace(folder / "m.tmp", folder / MODEL)
    os.replace(folder / "d.tmp.npz", folder / DATA)
    (folder / "s.tmp").write_text(json.dumps(state, indent=1) + "\n")
    os.replace(folder / "s.tmp", folder / STATE)
