"""Where things are in each scene: support surface, ROI, drop region, camera mount.

World frame: z up, origin on the floor below the centre of the workspace. All lengths in
metres. What belongs to the scene's model is defined once, as sites of
``assets/<scene>/scene.xml`` read here (without MuJoCo): the support surface, the ROI's
corners, the camera mount, the robot's mount and the carry point. What is a choice of the
drop protocol (drop region, jitter), the escape bounds and the wording stay here.

Camera mount. The paper puts the D435 above the workspace looking down (Figure 1) without
giving the distance. We mount it looking straight down (image x = world +x, image up =
world +y) at a height where the whole ROI is in view with margin and the towels stay
beyond 0.5 m, where the D435's RMS depth error is below 2 mm:

* table: 0.80 m above the table top (camera at z = 1.55 m);
* basket: 0.95 m above the basket floor (camera at z = 0.96 m, 0.655 m above the rim).

ROI. The paper's Get_ROI (Algorithm 1, step 1) only "extracts the region containing the
towels". Ours is an axis-aligned world box: for the basket, its interior 1 cm inside the
walls, from 3 mm above the floor to just below the rim (so walls, rim and bare floor are
excluded); for the table, the 0.70 × 0.60 m working area in front of the robot (the part
of the top a UR5e beside the table reaches pointing straight down; towels are dropped
inside it) from 3 mm above its surface.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Box:
    """An axis-aligned box, ``lo`` and ``hi`` corners in world coordinates."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the (..., 3) points inside the box (NaN points are outside)."""
        p = np.asarray(points)
        with np.errstate(invalid="ignore"):
            return np.all((p >= self.lo) & (p <= self.hi), axis=-1)


@dataclasses.dataclass(frozen=True)
class Layout:
    """Geometry of one scene.

    Attributes:
        name: scene name on the command line.
        asset: folder under ``assets/`` holding ``scene.xml``.
        support_height: z of the surface the towels land on.
        roi: the region of interest handed to the planners (world frame).
        drop_half_extent: towels are dropped with their x-y bounding box inside this
            half-extent around the origin.
        drop_jitter: half-range of the random x-y offset of each drop centre.
        camera_height: z of the camera's optical centre.
        bounds: vertices outside this box have escaped the scene (instability).
        carry_point: where the TCP takes what it holds before GN is read (the paper's
            "other basket", Figure 1i): beside the support, out of every pile's footprint,
            high enough that a towel hanging from the pads by its corner clears the support
            (a top-down pose the UR5e reaches at every closing angle).
        robot_mount: the robot base's default position (``RobotConfig.base_pos``).
        wording: where the towels lie, in a report's words ("in the laundry basket").

    Build one from a scene asset with :func:`layout_from_asset`.
    """

    name: str
    asset: str
    support_height: float
    roi: Box
    drop_half_extent: tuple[float, float]
    drop_jitter: tuple[float, float]
    camera_height: float
    bounds: Box
    carry_point: tuple[float, float, float]
    robot_mount: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wording: str = ""


#: the sites every scene's ``scene.xml`` defines (see the module docstring)
SITES = ("support", "roi_lo", "roi_hi", "camera_mount", "robot_mount", "carry_point")


def scene_sites(asset: str) -> dict[str, tuple[float, float, float]]:
    """The positions of the :data:`SITES` in ``assets/<asset>/scene.xml`` (world frame:
    they are children of the worldbody), read from the XML without MuJoCo."""
    import xml.etree.ElementTree as ET

    from towelsim.assets import asset_path
    from towelsim.errors import ConfigError

    root = ET.fromstring(asset_path(asset, "scene.xml").read_text())
    found = {}
    for site in root.iterfind("./worldbody/site"):
        if site.get("name") in SITES:
            x, y, z = (float(v) for v in site.get("pos", "0 0 0").split())
            found[site.get("name")] = (x, y, z)
    missing = [name for name in SITES if name not in found]
    if missing:
        raise ConfigError(f"assets/{asset}/scene.xml defines no site {missing} in its worldbody")
    return found


def layout_from_asset(
    name: str,
    *,
    drop_half_extent: tuple[float, float],
    drop_jitter: tuple[float, float],
    bounds: Box,
    wording: str,
    asset: str | None = None,
) -> Layout:
    """A :class:`Layout` whose geometry comes from the scene asset's sites."""
    from towelsim.errors import ConfigError

    asset = asset or name
    sites = scene_sites(asset)
    camera = sites["camera_mount"]
    if camera[:2] != (0.0, 0.0):
        raise ConfigError(f"{asset}: the camera mount must lie on the z axis, got {camera}")
    return Layout(
        name=name,
        asset=asset,
        support_height=sites["support"][2],
        roi=Box(lo=sites["roi_lo"], hi=sites["roi_hi"]),
        drop_half_extent=drop_half_extent,
        drop_jitter=drop_jitter,
        camera_height=camera[2],
        bounds=bounds,
        carry_point=sites["carry_point"],
        robot_mount=sites["robot_mount"],
        wording=wording,
    )


BASKET = layout_from_asset(
    "basket",
    drop_half_extent=(0.255, 0.175),
    drop_jitter=(0.04, 0.03),
    # wide enough for a towel hanging from the carry point beside the basket
    bounds=Box(lo=(-1.0, -1.0, -0.05), hi=(1.0, 1.0, 1.5)),
    wording="in the laundry basket",
)  # carry point beyond the +x wall, 55 cm above the rim

TABLE = layout_from_asset(
    "table",
    drop_half_extent=(0.33, 0.28),
    drop_jitter=(0.05, 0.04),
    bounds=Box(lo=(-1.5, -1.5, -0.05), hi=(1.5, 1.5, 2.5)),
    wording="on the table",
)  # carry point beyond the near edge, beside the robot, 55 cm up

LAYOUTS: dict[str, Layout] = {layout.name: layout for layout in (BASKET, TABLE)}


def get_layout(name: str) -> Layout:
    """Look a scene layout up by name, with a clear error listing the known ones."""
    try:
        return LAYOUTS[name]
    except KeyError:
        from towelsim.errors import ConfigError

        raise ConfigError(f"unknown scene {name!r}; choose one of {sorted(LAYOUTS)}") from None
