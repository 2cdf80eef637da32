"""Towel kinds: the paper's "white towel" and "white square towel" as MuJoCo flex cloth.

The paper (§4) says only that the two kinds differ "in size and thickness". We model them as
two common commercial terry articles — a 30 × 50 cm face towel and a thinner 30 × 30 cm
square towel (wash cloth) — and take their physical parameters from published fabric data
for terry (loop-pile) towelling:

* Mass per area and thickness. Terry towelling spans roughly 300–600 g/m² and 2–5 mm
  (compression thickness at low pressure); Karahan & Eren, "Experimental investigation of
  the effect of fabric parameters on static water absorption in terry fabrics", *Fibres &
  Textiles in Eastern Europe* 14(2):59–63, 2006; Krasteva & Kandzhikova, "Objective
  evaluation of terry fabric handle", *J. Textile & Apparel Technology & Management* (JTATM),
  NC State University.
* Bending. Stiffness is stated as the ASTM D1388 cantilever *bending length* ``c`` (the
  overhang at which a strip's tip droops to 41.5°, divided by two). Peirce (1930), "The
  'handle' of cloth as a measurable quantity", *J. Textile Institute* 21:T377, gives the
  flexural rigidity per unit width ``G = W c³`` with ``W`` the weight per area. Terry
  towels are soft: bending lengths of 2–4 cm are typical (Krasteva & Kandzhikova, above,
  report the bending stiffness of terry fabrics among the handle parameters; Kawabata's
  KES-FB2 bending rigidity of towelling is of order 0.1–1 gf·cm²/cm, i.e. 1e-5–1e-4 N·m).
* Stretch. Terry is extensible but not elastic like a knit: the KES-FB1 extension at
  500 gf/cm (≈ 490 N/m) is of order 5–15 %, i.e. a secant membrane stiffness of a few
  thousand N/m.
* Bending hysteresis and creases. Fabric bending is strongly hysteretic (yarn-yarn
  friction; Lahey & Heppler, "Mechanical modeling of fabrics in bending", *J. Applied
  Mechanics* 71(1):32–40, 2004): a towel keeps a sharp crease, an elastic plate springs
  flat. MuJoCo's shell bending plasticity is *perfect* plasticity (the moment stops growing
  at yield), which would cap the bending moment of the cloth everywhere beyond yield — the
  ASTM D1388 cantilever itself bends to κ ≈ 2/c ≈ 70–80 m⁻¹ at the clamp. We therefore
  let only creases tighter than a 1 cm radius set permanently (``κ_y = 100 m⁻¹``, above
  any curvature of the cantilever test, so the cited bending length is unaffected), as a
  pressed crease does; the outer-fibre yield strain of the equivalent shell is
  ``ε_y = κ_y t / 2``.
* Friction. Terry-on-terry and terry-on-surface kinetic friction coefficients of 0.4–0.7
  are reported (Krasteva & Kandzhikova include the dynamic friction coefficient); we use 0.6.

Mapping to a MuJoCo shell. A flex shell with Young's modulus ``E``, Poisson ratio ``ν`` and
(mechanical) thickness ``t`` has membrane stiffness ``E t`` (N/m) and bending stiffness
``D = E t³ / (12 (1 − ν²))`` (N·m). Cloth is not a homogeneous plate — its bending rigidity
is far below that of a solid plate of the same thickness and tensile stiffness — so the two
published figures (``E t`` and ``G``) are matched by solving for an *equivalent* ``E`` and
``t``; the geometric thickness is used only for collision (the flex radius is half of it).
``tests/test_towels.py`` checks the result with a simulated ASTM D1388 cantilever test.

These values are fixed from the sources above; they are never tuned to grasp outcomes.
"""

from __future__ import annotations

import dataclasses
import math

GRAVITY = 9.81


@dataclasses.dataclass(frozen=True)
class TowelKind:
    """Physical parameters of one towel kind (SI units).

    Attributes:
        name: registry name used on the command line.
        description: what it stands for in the paper.
        label: the paper's name for a pile of them, in a report ("white towels").
        size: (length, width) of the flat towel in metres.
        mass_per_area: areal density in kg/m² (GSM / 1000).
        thickness: geometric thickness in metres; the collision radius is half of it.
        bending_length: ASTM D1388 cantilever bending length ``c`` in metres.
        membrane_stiffness: secant in-plane tensile stiffness ``E t`` in N/m.
        poisson: in-plane Poisson ratio of the equivalent shell.
        friction: sliding friction coefficient (cloth-cloth and cloth-surface).
        damping: Rayleigh damping of the elasticity, in seconds (numerical, see scene).
        bending_yield_curvature: curvature (1/m) beyond which bending is plastic.
    """

    name: str
    description: str
    size: tuple[float, float]
    mass_per_area: float
    thickness: float
    bending_length: float
    membrane_stiffness: float
    poisson: float = 0.3
    friction: float = 0.6
    damping: float = 0.002
    bending_yield_curvature: float = 100.0
    label: str = ""

    @property
    def area(self) -> float:
        return self.size[0] * self.size[1]

    @property
    def mass(self) -> float:
        """Total mass in kg."""
        return self.area * self.mass_per_area

    @property
    def flexural_rigidity(self) -> float:
        """Peirce's ``G = W c³`` per unit width, in N·m."""
        return self.mass_per_area * GRAVITY * self.bending_length**3

    @property
    def shell_thickness(self) -> float:
        """Equivalent mechanical thickness ``t`` so that ``E t`` and ``D`` both match."""
        d = self.flexural_rigidity * (1.0 - self.poisson**2)
        return math.sqrt(12.0 * d / self.membrane_stiffness)

    @property
    def young(self) -> float:
        """Equivalent Young's modulus ``E = (E t) / t`` in Pa."""
        return self.membrane_stiffness / self.shell_thickness

    @property
    def bending_yield_strain(self) -> float:
        """MuJoCo's bending yield: outer-fibre strain ``κ_y t / 2`` of the equivalent shell."""
        return 0.5 * self.bending_yield_curvature * self.shell_thickness

    @property
    def radius(self) -> float:
        """Collision radius of the flex (half the geometric thickness)."""
        return 0.5 * self.thickness

    def grid_count(self, spacing: float) -> tuple[int, int]:
        """Number of vertices along length and width for a target vertex spacing."""
        if spacing <= 0:
            raise ValueError(f"mesh spacing must be positive, got {spacing}")
        return tuple(max(2, round(s / spacing) + 1) for s in self.size)  # type: ignore[return-value]


TOWEL = TowelKind(
    name="towel",
    description='the paper\'s "white towel": a 30 x 50 cm terry face towel',
    label="white towels",
    size=(0.50, 0.30),
    mass_per_area=0.450,
    thickness=0.004,
    bending_length=0.030,
    membrane_stiffness=3000.0,
)

SQUARE_TOWEL = TowelKind(
    name="square_towel",
    description='the paper\'s "white square towel": a thinner 30 x 30 cm terry square towel',
    label="white square towels",
    size=(0.30, 0.30),
    mass_per_area=0.300,
    thickness=0.0025,
    bending_length=0.025,
    membrane_stiffness=2000.0,
)

TOWEL_KINDS: dict[str, TowelKind] = {k.name: k for k in (TOWEL, SQUARE_TOWEL)}


def get_towel_kind(name: str) -> TowelKind:
    """Look a towel kind up by name, with a clear error listing the known ones."""
    try:
        return TOWEL_KINDS[name]
    except KeyError:
        from towelsim.errors import ConfigError

        raise ConfigError(
            f"unknown towel kind {name!r}; choose one of {sorted(TOWEL_KINDS)}"
        ) from None
