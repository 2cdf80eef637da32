"""MJCF assets (Menagerie layout), shipped as package data."""

from importlib import resources


def asset_path(*parts: str):
    """Path of a file shipped in ``towelsim.assets`` (works in editable and wheel installs)."""
    return resources.files("towelsim.assets").joinpath(*parts)
