"""MJCF assets (Menagerie layout), shipped as package data."""

import functools
from importlib import resources


def asset_path(*parts: str):
    """Path of a file shipped in ``towelsim.assets`` (works in editable and wheel installs)."""
    return resources.files("towelsim.assets").joinpath(*parts)


@functools.cache
def gripper_stroke(asset: str = "gripper") -> float:
    """The largest opening between the pads (m) of a gripper asset: the upper end of its
    ``gripper`` actuator's ``ctrlrange``, read from the XML (no MuJoCo), so that the
    stroke is written once, in the model. Read once per process (cached)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(asset_path(asset, f"{asset}.xml").read_text())
    for actuator in root.iterfind("./actuator/*"):
        if actuator.get("name") == "gripper":
            return float(actuator.get("ctrlrange").split()[1])
    raise ValueError(f"assets/{asset}/{asset}.xml has no actuator named 'gripper'")
