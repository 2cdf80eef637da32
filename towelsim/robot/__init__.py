"""The robot: the UR5e with its gripper and mink IK (``arm``), element names (``names``),
the pick execution (``grasp``), the pinch grasp model (``pinch``, its MuJoCo-free
geometry in ``capture``) and the GN rule (``outcome``).

``towelsim.robot`` was one module before these were a package: its names
(``RobotConfig``, ``robot_config``, ``attach_robot``, ``RobotHandle``, ``RobotIK``, ...)
are still read from here, lazily from ``towelsim.robot.arm``.
"""

_SUBMODULES = frozenset({"arm", "names", "grasp", "pinch", "capture", "outcome"})


def __getattr__(name: str):
    if name.startswith("__") or name in _SUBMODULES:  # a submodule: let the import find it
        raise AttributeError(name)
    import importlib

    arm = importlib.import_module("towelsim.robot.arm")
    try:
        return getattr(arm, name)
    except AttributeError:
        raise AttributeError(f"module 'towelsim.robot' has no attribute {name!r}") from None
