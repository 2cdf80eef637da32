"""The pinch grasp model (the default): capture on the cloth surface, Coulomb's limit with the
measured grip force, the known cases, release, determinism and resuming from saved states.

The contact model keeps its own tests (``tests/test_grasp.py``).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from towelsim.experiments.bench.bench_pinch import TOLERANCE, hanging_towel_scene, pullout

from towelsim.known_cases import ACROSS, DOWN, case_scene, run_case
from towelsim.robot.capture import PinchBox, capture, stack_friction, triangles_cross_box
from towelsim.robot.grasp import PickConfig, Picker
from towelsim.robot.outcome import Failure
from towelsim.robot.pinch import PinchConfig

BOX = PinchBox(x_lo=-0.001, x_hi=0.001, half_width=0.01, length=0.04)


def _triangle(*corners) -> np.ndarray:
    return np.array([corners], dtype=float)


# -- geometry ------------------------------------------------------------------------------------
def test_a_layer_crossing_between_the_pads_is_captured_without_a_vertex_inside():
    # a 5 cm triangle standing in the plane x = 0, across the whole pad: no vertex in the box
    layer = _triangle((0.0, -0.05, 0.02), (0.0, 0.05, 0.02), (0.0, 0.0, -0.08))
    assert capture(layer, BOX).tolist() == [True]


def test_cloth_under_the_tips_or_beside_the_pads_is_not_captured():
    under = _triangle((-0.05, -0.05, 0.002), (0.05, -0.05, 0.002), (0.0, 0.05, 0.002))
    beside = _triangle((0.0, 0.02, -0.01), (0.0, 0.06, -0.01), (0.0, 0.04, -0.03))
    outside = _triangle((0.01, -0.05, 0.0), (0.01, 0.05, 0.0), (0.01, 0.0, -0.05))
    assert capture(np.concatenate([under, beside, outside]), BOX).tolist() == [False] * 3


def test_the_separating_axis_test_agrees_with_sampling():
    rng = np.random.default_rng(0)
    tris = rng.uniform(-0.03, 0.03, size=(300, 3, 3))
    centre, half = np.zeros(3), np.array([0.01, 0.005, 0.008])
    fast = triangles_cross_box(tris, centre, half)
    w = rng.dirichlet(np.ones(3), size=4000)  # points on each triangle
    pts = np.einsum("sk,nkj->nsj", w, tris)
    sampled = np.all(np.abs(pts - centre) <= half, axis=2).any(axis=1)
    assert np.all(fast[sampled])  # every sampled hit is a hit
    assert fast.sum() - sampled.sum() <= 0.1 * max(1, fast.sum())  # few thin misses


def test_the_capture_geometry_runs_without_mujoco():
    import subprocess
    import sys

    code = "import sys, towelsim.robot.capture; assert 'mujoco' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_stack_friction_follows_the_layers():
    mu_pad, mu_cloth = 1.0, 0.6
    assert stack_friction(np.array([0.0]), np.array([3]), mu_pad, mu_cloth) == {3: 2.0}
    fold = stack_friction(np.array([-1.0, 1.0]), np.array([0, 0]), mu_pad, mu_cloth)
    assert fold == {0: 2.0}  # one towel's two layers move together: both faces on a pad
    two = stack_friction(np.array([-2, -1, 1, 2.0]), np.array([0, 1, 1, 0]), mu_pad, mu_cloth)
    assert two == pytest.approx({0: 2 * mu_pad + 2 * mu_cloth, 1: 2 * mu_cloth})


# -- Coulomb's law -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pullouts():
    full = pullout()
    return full, pullout(0.5 * full.grip_N)


def test_pull_out_matches_coulombs_prediction(pullouts):
    full, half = pullouts
    assert full.captured == [0]
    assert full.grip_N == pytest.approx(20.0, rel=0.05)  # the gripper's force limit, measured
    assert full.capacity_N == pytest.approx(2 * PinchConfig().mu_pad * full.grip_N)
    assert abs(full.error) <= TOLERANCE, full


def test_pull_out_is_proportional_to_the_grip_force(pullouts):
    full, half = pullouts
    assert half.grip_N == pytest.approx(0.5 * full.grip_N, rel=0.05)
    assert abs(half.error) <= TOLERANCE, half
    assert half.pullout_N / full.pullout_N == pytest.approx(0.5, rel=TOLERANCE)


def _tethered_pull(grip_force: float, stretch: float) -> tuple[list, float]:
    """The hanging towel pinched, its bottom row held fixed as if pinned under a pile, the
    gripper's force limit ``grip_force``; the pinned row is then pulled ``stretch`` metres
    down over 1 s and held. Returns (the pinch's releases, its capacity)."""
    scene, picker = hanging_towel_scene()
    m, d = scene.model, scene.data
    m.actuator_forcerange[scene.robot.gripper_actuator] = [-grip_force, grip_force]
    scene.robot.grip(d)
    scene.step(100)
    pinch = picker.pinch
    assert pinch.capture() == [0]
    capacity = pinch.capacity(0)
    t = scene.towels[0]
    bottom = np.flatnonzero(np.isclose(t.flat[:, 1], t.flat[:, 1].max()))
    z0 = d.qpos[t.qpos[bottom, 2]].copy()
    for k in range(300):
        d.qpos[t.qpos[bottom, 2]] = z0 - stretch * min(1.0, k / 200)
        d.qvel[t.dof[bottom]] = 0.0
        scene.step(1)
        pinch.update()
    return pinch.releases, capacity


def test_a_pinned_towel_is_torn_out_only_when_the_pull_exceeds_its_capacity():
    # pulled 6 cm down, the pinned towel loads its pinch with ~2 N
    held, cap_high = _tethered_pull(grip_force=20.0, stretch=0.06)
    assert held == []  # against a 40 N capacity it holds
    torn, cap_low = _tethered_pull(grip_force=0.5, stretch=0.06)
    assert cap_low == pytest.approx(cap_high / 40, rel=0.05)
    assert torn and torn[-1].bindings_left == 0  # against 1 N it is torn out
    assert all(r.load > r.capacity for r in torn)


def test_opening_the_gripper_releases_everything():
    scene, picker = hanging_towel_scene()
    scene.robot.grip(scene.data)
    scene.step(100)
    assert picker.pinch.capture() == [0]
    scene.robot.set_gripper_target(scene.data, 0.03)
    scene.step(1)
    picker.pinch.update()
    assert picker.pinch.held == []
    connect = scene.model.eq_type == mujoco.mjtEq.mjEQ_CONNECT
    assert connect.sum() > 100 and not scene.data.eq_active[connect].any()  # all bindings off


# -- the known cases --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fold():
    return run_case("fold")


def test_a_fold_lifts_one_towel(fold):
    assert fold.gn == 1 and fold.failure is Failure.NONE, fold
    assert fold.captured == [0] and fold.held == [0]
    assert "carry_out" in fold.phase_wall_s  # read beside the table, not above it


def test_a_flat_towel_lifts_nothing():
    result = run_case("flat")
    assert result.gn == 0 and result.captured == [], result


def test_two_towels_folded_together_lift_both():
    result = run_case("two_fold")
    assert result.gn == 2 and result.failure is Failure.DOUBLE_GRASP, result
    assert result.captured == [0, 1]


def _no_friction_in_the_hold(monkeypatch) -> None:
    """The pads close with their own friction, but what they catch is held with Σμ = 0:
    Coulomb's limit is zero, so the hold itself must let go."""
    import towelsim.robot.pinch as pinch_module

    real = pinch_module.stack_friction

    def frictionless(*args, **kwargs):
        return {towel: 0.0 for towel in real(*args, **kwargs)}

    monkeypatch.setattr(pinch_module, "stack_friction", frictionless)


def test_a_pinch_with_no_friction_lets_go_of_the_fold_it_caught(monkeypatch):
    _no_friction_in_the_hold(monkeypatch)
    result = run_case("fold")
    assert result.captured == [0]
    assert result.gn == 0 and result.failure is Failure.SLIPPED, result
    assert result.releases and result.releases[-1]["bindings_left"] == 0
    assert all(r["capacity"] == 0.0 and r["load"] > 0.0 for r in result.releases)


def test_frictionless_pads_squeeze_the_rounded_fold_out_below_their_tips():
    # Under MuJoCo 4.2 (box-flex contacts with edges) frictionless pads closing on the
    # fold's rounded crease push it down and out past their tips, as a wedge squeezes a
    # soap bar: nothing is between the pads when they have closed, so nothing is caught.
    # Under 4.1 part of the crease stayed between the pads and slipped out in the lift.
    result = run_case("fold", PickConfig(pinch=PinchConfig(mu_pad=0.0, mu_cloth=0.0)))
    assert result.gn == 0 and result.failure is Failure.EMPTY_GRASP, result
    assert result.captured == [] and not result.releases


def test_the_same_case_gives_the_same_result_and_release_times(fold, monkeypatch):
    again = run_case("fold")
    assert (again.gn, again.lifted, again.releases) == (fold.gn, fold.lifted, fold.releases)
    _no_friction_in_the_hold(monkeypatch)
    a, b = run_case("fold"), run_case("fold")
    assert a.releases == b.releases and a.releases


def test_a_saved_pile_resumes_bit_for_bit_under_the_pinch_model(tmp_path):
    scene, point = case_scene("fold")
    scene.save(tmp_path / "pile.npz")
    loaded, _ = case_scene("fold")
    loaded.load(tmp_path / "pile.npz")
    results = [
        Picker(s, PickConfig(resettle=False)).pick(point, DOWN, ACROSS) for s in (scene, loaded)
    ]
    assert results[0].to_dict() | {"phase_wall_s": {}} == results[1].to_dict() | {
        "phase_wall_s": {}
    }
    np.testing.assert_array_equal(scene.data.qpos, loaded.data.qpos)
    np.testing.assert_array_equal(scene.data.eq_active, loaded.data.eq_active)


# -- piles built intersection-free -------------------------------------------------------------
def test_towels_dropped_intersection_free_do_not_sink_into_each_other(tmp_path):
    import json

    from towelsim.experiments.studies import clump_study

    args = ["--piles", "1", "--towels", "3", "--out", str(tmp_path)]
    assert clump_study.main(args) == 0
    rows = {r["contact"]: r for r in json.loads((tmp_path / "rows.json").read_text())}
    free, constraint = rows["intersection_free"], rows["constraint"]
    assert constraint["deep_share"] > 0.02  # dropped under the constraint contact: sunk in
    assert free["deep_share"] == 0.0 and free["stress_over_weight"] < 1.5
    assert free["gn"] == 1  # the top towel, lifted by one point, comes up alone
    assert "| intersection_free | 1 |" in (tmp_path / "summary.md").read_text()
