"""The paper's Tables 1–6 as data (``data/paper_tables.csv``).

Source: X. Wang, X. Jiang, J. Zhao, S. Wang, T. Yang and Y. Liu, "Picking Towels in Point
Clouds", *Sensors* 19(3):713, 2019, §4 (CC BY 4.0, © 2019 the authors). The numbers are
typed in from the article; ``data/README.md`` notes the one correction (Table 3,
experiment 3: 24 tries, not the printed 18).

Each table is one setting of the protocol (planner, towel kind, scene, protocol) and its
experiments' GN counts::

    from towelsim.paper.tables import paper_tables
    table = paper_tables()[6]
    table.planner, table.total.gn1, table.total.tries   # "convex_wrinkle", 75, 100
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
from importlib import resources

from towelsim.reporting.tally import GNCounts

#: the two protocols of §4
UNTIL_EMPTY = "until_empty"  # Tables 1–4: pick until the pile is empty, every try counts
FIXED_TRIES = "20_tries"  # Tables 5–6: 20 successive tries on a pile

#: the towels in every pile of the paper's Tables 1–4 ("we pick 20 white towels")
PAPER_PILE_SIZE = 20
#: tries per pile in Tables 5–6
PAPER_TRIES_PER_PILE = 20
#: experiments per table
PAPER_EXPERIMENTS = {1: 10, 2: 10, 3: 10, 4: 10, 5: 5, 6: 5}
#: Tables 5 and 6 start from the same piles (paired): they share a pile key
PAIRED_TABLES = (5, 6)


@dataclasses.dataclass(frozen=True)
class PaperTable:
    """One of the paper's tables."""

    number: int
    planner: str
    towel: str
    scene: str
    protocol: str
    experiments: tuple[GNCounts, ...]

    @property
    def total(self) -> GNCounts:
        return sum(self.experiments, GNCounts(0, 0, 0))


@functools.cache
def paper_tables() -> dict[int, PaperTable]:
    """Tables 1–6 by number, read from the packaged CSV."""
    text = resources.files("towelsim.paper").joinpath("data", "paper_tables.csv")
    rows = list(csv.DictReader(io.StringIO(text.read_text())))
    tables: dict[int, PaperTable] = {}
    for number in sorted({int(r["table"]) for r in rows}):
        mine = sorted((r for r in rows if int(r["table"]) == number), key=_experiment)
        tables[number] = _table(number, mine)
    return tables


def _experiment(row: dict) -> int:
    return int(row["experiment"])


def _table(number: int, rows: list[dict]) -> PaperTable:
    first = rows[0]
    counts = []
    for r in rows:
        c = GNCounts(int(r["gn0"]), int(r["gn1"]), int(r["gn2"]))
        if c.tries != int(r["tries"]):
            raise ValueError(f"paper_tables.csv: table {number} row {r['experiment']} total")
        counts.append(c)
    return PaperTable(
        number=number,
        planner=first["planner"],
        towel=first["towel"],
        scene=first["scene"],
        protocol=first["protocol"],
        experiments=tuple(counts),
    )


def overall(numbers=(1, 2, 3, 4)) -> GNCounts:
    """The paper's headline total: Tables 1–4, 692 successes in 868 tries."""
    tables = paper_tables()
    return sum((tables[n].total for n in numbers), GNCounts(0, 0, 0))
