"""``towelsim bench pinch``: the pinch grasp model checked against Coulomb's law.

Two measurements and four known cases, all under the pinch model (:mod:`towelsim.robot.pinch`):

* **Pull-out.** A square towel hangs as one flat layer between the open pads (the arm holds
  the gripper still, 1.2 m above the floor, pointing down), weightless (gravity
  compensated) so that only the pull loads it. The gripper closes with its force limit and
  the pinch captures the layer; then a downward force spread evenly over the towel's
  vertices is ramped up at ``--rate`` N/s until the towel slips out. Coulomb's prediction
  for one layer across both pads is ``capacity = 2 μ_pad F_n`` with ``F_n`` the grip
  force measured at the capture; ``pullout_N`` is the pull at which the last binding let
  go. The same at half the grip force (the actuator's force limit halved) must give half.
* **Known cases** (:mod:`towelsim.known_cases`): a fold lifts one towel (GN 1), a flat towel
  none (GN 0), two towels folded together both (GN 2), and the fold with μ = 0 (pads and
  cloth) none.

It prints a table, writes ``--json`` as ``{"mu_pad", "mu_cloth", "grip_N", "capacity_N",
"pullout_N", "pullout_half_grip_N", "cases": {"fold", "flat", "two_fold",
"frictionless_fold"}}`` and exits with status 1 if a check fails: pull-out within
``TOLERANCE`` of the prediction at both grip forces, each case's GN as expected.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

#: Pull-out within this share of Coulomb's prediction (the tests use the same).
TOLERANCE = 0.15
#: Where the gripper holds the hanging towel (TCP, world) and how far the towel's top edge
#: reaches above the pad tips (m; the pads are 40 mm long).
HOLD_POINT = (0.0, 0.0, 1.20)
TOP_ABOVE_TIPS = 0.03
#: Expected GN of each case.
EXPECTED = {"fold": 1, "flat": 0, "two_fold": 2, "frictionless_fold": 0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    parser.add_argument("--rate", type=float, default=10.0, help="pull ramp (N/s)")
    parser.add_argument("--no-cases", action="store_true", help="skip the known cases")
    parser.add_argument("--plot", type=Path, default=None, help="draw the pull-outs here (PNG)")


@dataclasses.dataclass
class Pullout:
    """One pull-out test: the measured grip force, Coulomb's capacity, the pull at slip."""

    grip_N: float
    capacity_N: float
    pullout_N: float
    captured: list[int]
    releases: int
    #: (pull N, load on the binding N) at every step until the slip
    trace: list[tuple[float, float]] = dataclasses.field(default_factory=list)

    @property
    def error(self) -> float:
        return self.pullout_N / self.capacity_N - 1.0


def hanging_towel_scene(pinch_cfg=None):
    """A table scene whose gripper, open, holds still at :data:`HOLD_POINT` with a square
    towel hanging flat between its pads, weightless; returns (scene, picker)."""
    from towelsim.robot.arm import top_down_pose
    from towelsim.robot.grasp import PickConfig, Picker
    from towelsim.sim.scene import SceneConfig
    from towelsim.world import build_scene

    scene = build_scene(SceneConfig(scene="table", towel="square_towel", num_towels=1, robot=True))
    cfg = PickConfig(resettle=False, pinch=pinch_cfg) if pinch_cfg else PickConfig(resettle=False)
    picker = Picker(scene, cfg)
    result = picker.ik.solve(top_down_pose(HOLD_POINT, 0.0), symmetric=True)
    m, d = scene.model, scene.data
    scene.robot.move_arm(m, d, result.q)
    scene.robot.set_opening(m, d, 0.030)
    p, r = scene.robot.tcp_pose(d)
    flat = scene.towels[0].flat  # (u, v): u across the pads, v hangs down
    sheet = (
        p
        + np.outer(flat[:, 0], r[:, 1])
        + np.outer(TOP_ABOVE_TIPS - (flat[:, 1] - flat[:, 1].min()), [0.0, 0.0, 1.0])
    )
    scene.place(0, sheet)
    m.body_gravcomp[scene.towels[0].body] = 1.0
    return scene, picker


def pullout(grip_force: float | None = None, rate: float = 10.0, pinch_cfg=None) -> Pullout:
    """Close on the hanging towel (with ``grip_force`` as the gripper's limit, N; ``None``:
    the model's) and pull it down with a force ramped at ``rate`` N/s until it slips."""
    scene, picker = hanging_towel_scene(pinch_cfg)
    m, d = scene.model, scene.data
    act = scene.robot.gripper_actuator
    if grip_force is not None:
        m.actuator_forcerange[act] = [-grip_force, grip_force]
    scene.robot.grip(d)
    scene.step(round(picker.cfg.close_time / m.opt.timestep))
    pinch = picker.pinch
    captured = pinch.capture()
    grip = pinch.grip_force()
    capacity = pinch.capacity(0) if 0 in pinch.bound else 0.0
    bodies = scene.towels[0].body
    pull = 0.0
    limit = 3.0 * max(capacity, 1.0)
    trace = []
    while pinch.held and pull < limit:
        pull += rate * m.opt.timestep
        d.xfrc_applied[bodies, 2] = -pull / len(bodies)
        scene.step(1)
        if 0 in pinch.bound:
            trace.append((pull, pinch.loads()[0][0]))
        pinch.update()
    d.xfrc_applied[bodies] = 0.0
    return Pullout(grip, capacity, pull, captured, len(pinch.releases), trace)


def case_gn(name: str) -> int:
    """GN of a known case under the pinch model (``frictionless_fold``: the fold, μ = 0)."""
    from towelsim.known_cases import run_case
    from towelsim.robot.grasp import PickConfig
    from towelsim.robot.pinch import PinchConfig

    if name == "frictionless_fold":
        return run_case("fold", PickConfig(pinch=PinchConfig(mu_pad=0.0, mu_cloth=0.0))).gn
    return run_case(name, PickConfig()).gn


def run(args: argparse.Namespace) -> int:
    from towelsim.robot.pinch import PinchConfig
    from towelsim.sim.towels import get_towel_kind

    cfg = PinchConfig()
    full = pullout(rate=args.rate)
    half = pullout(0.5 * full.grip_N, rate=args.rate)
    cases = {} if args.no_cases else {name: case_gn(name) for name in EXPECTED}
    mu_cloth = get_towel_kind("square_towel").friction if cfg.mu_cloth is None else cfg.mu_cloth
    figures = {
        "mu_pad": cfg.mu_pad,
        "mu_cloth": mu_cloth,
        "grip_N": round(full.grip_N, 3),
        "capacity_N": round(full.capacity_N, 3),
        "pullout_N": round(full.pullout_N, 3),
        "pullout_half_grip_N": round(half.pullout_N, 3),
        "cases": cases,
    }
    checks = {
        "pull-out at the full grip within 15 % of 2 mu_pad F_n": abs(full.error) <= TOLERANCE,
        "pull-out at half the grip within 15 % of its prediction": abs(half.error) <= TOLERANCE,
    }
    checks |= {f"{n}: GN {EXPECTED[n]}": gn == EXPECTED[n] for n, gn in cases.items()}
    _print(full, half, cases, checks)
    if args.plot is not None:
        plot(full, half, args.plot)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0 if all(checks.values()) else 1


def plot(full: Pullout, half: Pullout, path: Path) -> None:
    """The load on the pinch against the pull, with Coulomb's capacity, for both grips."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for p, colour, name in ((full, "C0", "full grip"), (half, "C1", "half grip")):
        pull, load = np.array(p.trace).T if p.trace else (np.zeros(0), np.zeros(0))
        ax.plot(pull, load, color=colour, label=f"{name}: load on the bindings")
        ax.axhline(p.capacity_N, color=colour, ls="--", label=f"2 μ_pad F_n = {p.capacity_N:.1f} N")
        ax.axvline(p.pullout_N, color=colour, ls=":", label=f"slipped out at {p.pullout_N:.1f} N")
    ax.set_xlabel("pull on the towel (N)")
    ax.set_ylabel("tangential load on the pinch (N)")
    ax.set_title("towelsim bench pinch: pull-out against Coulomb's law")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _print(full: Pullout, half: Pullout, cases: dict, checks: dict) -> None:
    print("| test | grip F_n (N) | Coulomb 2 mu_pad F_n (N) | pull-out (N) | error |")
    print("|---|---|---|---|---|")
    for name, p in (("full grip", full), ("half grip", half)):
        print(
            f"| {name} | {p.grip_N:.2f} | {p.capacity_N:.2f} | {p.pullout_N:.2f} "
            f"| {100 * p.error:+.1f} % |"
        )
    if cases:
        print("\n| known case | GN | expected |\n|---|---|---|")
        for name, gn in cases.items():
            print(f"| {name} | {gn} | {EXPECTED[name]} |")
    print()
    for name, ok in checks.items():
        print(f"{'ok  ' if ok else 'FAIL'} {name}")
