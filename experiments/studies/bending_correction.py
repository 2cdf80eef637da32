"""Would a bending correction per mesh spacing make the cloth itself mesh-independent?

The simulated ASTM D1388 cantilever (:func:`towelsim.sim.material_tests.cantilever_test`)
reads the towels' bending length low on coarse meshes: the discrete hinge's bending
converges at first order in the spacing (0.76 of the cited value at 3 cm, 0.91 at 1 cm).
One way to take that out of the benchmark's mesh dependence is to stiffen the cloth per
spacing, so that the cantilever reads the cited value at every spacing. This study finds
that correction and checks it against a second, independent measure of the same cloth,
the BS 5058 drape coefficient (:func:`towelsim.sim.drape.drape_test`). Nothing here reads a
success rate, and nothing here changes the towels the benchmark uses.

* **The correction.** For each towel kind and spacing, the bending length given to the
  simulation, ``c_in``, is found by the fixed-point iteration
  ``c_in <- c_in * c_cited / c_read(c_in)`` with the overhang held at the cited ``2 c``,
  until the cantilever reads ``c_cited`` within :data:`TOLERANCE`. The flexural rigidity
  goes as ``c³``, so the correction multiplies it by ``(c_in / c_cited)³``.
* **The check.** The drape coefficient of the plain and of the corrected cloth at each
  spacing. A correction that only undoes the cantilever's discretisation error should
  leave the drape as mesh-independent as it was, or make it more so.
* **The scenes' correction.** :mod:`towelsim.sim.bending` holds the ``towel`` rows'
  correction as a function of the cells spanning the overhang (``cells``) and applies it
  per triangle of size ``sqrt(2 A)``; the cantilever (on square cells, as a towel's grid
  has them, the strip as wide as the nearest whole number of cells to 25 mm) and the drape
  are read once more with it (``module_ratio``, ``drape_module``), on the cited cloth.

    python -m towelsim.experiments.studies.bending_correction --json OUT.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

#: the spacings tried (m)
SPACINGS = (0.05, 0.03, 0.02, 0.015, 0.01, 0.0075, 0.005)
#: the cantilever must read the cited bending length within this share
TOLERANCE = 0.005
#: the most fixed-point iterations
MAX_ITERATIONS = 12


def read_ratio(kind, spacing: float, c_in: float | None = None, corrected: bool = False) -> float:
    """c read / c cited by the cantilever at ``spacing``, the cloth given ``c_in`` (None:
    the cited value), the overhang the cited ``2 c``; ``corrected``: the cited cloth with
    the scenes' bending correction (:mod:`towelsim.sim.bending`) instead."""
    from towelsim.sim.material_tests import CantileverConfig, cantilever_test, square_cells

    cloth = kind if c_in is None else dataclasses.replace(kind, bending_length=c_in)
    overhang = 2.0 * kind.bending_length
    config = CantileverConfig(spacing=spacing)
    if corrected:  # on square cells, as a towel's grid has them: the correction reads their size
        config = square_cells(overhang, spacing, bending_correction=True)
    r = cantilever_test(cloth, overhang=overhang, config=config)
    if not r.settled:
        raise SystemExit(
            f"bending_correction: the cantilever did not settle ({kind.name}, {spacing})"
        )
    return r.bending_length / kind.bending_length


def correction(kind, spacing: float) -> dict:
    """The bending length to give the simulation at ``spacing`` so that the cantilever
    reads the cited one, and the flexural rigidity's multiplier it means."""
    plain = read_ratio(kind, spacing)
    c_in, ratio, iterations = kind.bending_length, plain, 0
    while abs(ratio - 1.0) > TOLERANCE and iterations < MAX_ITERATIONS:
        c_in /= ratio
        ratio = read_ratio(kind, spacing, c_in)
        iterations += 1
    return {
        "kind": kind.name,
        "spacing_mm": round(1000 * spacing, 2),
        "plain_ratio": round(plain, 4),
        "c_in_over_cited": round(c_in / kind.bending_length, 4),
        "rigidity_factor": round((c_in / kind.bending_length) ** 3, 3),
        "corrected_ratio": round(ratio, 4),
        "iterations": iterations,
        "converged": abs(ratio - 1.0) <= TOLERANCE,
    }


def drape(kind, spacing: float, c_in: float | None = None, corrected: bool = False) -> float:
    """The drape coefficient of the cloth (given ``c_in``, None: the cited) at ``spacing``;
    ``corrected``: the cited cloth under the scenes' bending correction."""
    from towelsim.sim.drape import drape_test

    cloth = kind if c_in is None else dataclasses.replace(kind, bending_length=c_in)
    return drape_test(cloth, mesh_spacing=spacing, bending_correction=corrected).drape_coefficient


def main(argv: list[str] | None = None) -> int:
    from towelsim.sim.towels import SQUARE_TOWEL, TOWEL

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spacings", type=float, nargs="+", default=[1000 * h for h in SPACINGS])
    parser.add_argument("--no-drape", action="store_true", help="the cantilever only")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if any(h <= 0 for h in args.spacings):
        raise SystemExit("bending_correction: every spacing must be positive (mm)")
    rows = []
    print(
        "| kind | spacing | cells of 2c | c read, plain | rigidity × | c read, corrected | "
        "c read, towelsim.sim.bending | drape, plain | drape, corrected | "
        "drape, towelsim.sim.bending |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind in (TOWEL, SQUARE_TOWEL):
        for mm in args.spacings:
            h = mm / 1000
            row = correction(kind, h)
            row["cells"] = max(1, round(2.0 * kind.bending_length / h))
            row["module_ratio"] = round(read_ratio(kind, h, corrected=True), 4)
            if not args.no_drape:
                row["drape_plain"] = round(drape(kind, h), 3)
                c_in = row["c_in_over_cited"] * kind.bending_length
                row["drape_corrected"] = round(drape(kind, h, c_in), 3)
                row["drape_module"] = round(drape(kind, h, corrected=True), 3)
            rows.append(row)
            print(
                f"| {kind.name} | {mm:g} mm | {row['cells']} | {row['plain_ratio']:.3f} | "
                f"{row['rigidity_factor']:.2f} | {row['corrected_ratio']:.3f} | "
                f"{row['module_ratio']:.3f} | {row.get('drape_plain', '–')} | "
                f"{row.get('drape_corrected', '–')} | {row.get('drape_module', '–')} |",
                flush=True,
            )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"tolerance": TOLERANCE, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
