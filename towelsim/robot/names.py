"""Names of the UR5e + parallel-gripper model (``assets/ur5e/ur5e.xml``), in one place.

These are the names inside the robot's own MJCF. Once the robot is attached to a towel
scene (:func:`towelsim.robot.arm.attach_robot`) every name is prefixed with :data:`PREFIX`;
use :func:`scoped` to get the name in the scene.
"""

from __future__ import annotations

#: Prefix of every robot element once attached to a scene.
PREFIX = "ur5e/"

# -- bodies ------------------------------------------------------------------------------
BASE = "base"
SHOULDER_LINK = "shoulder_link"
UPPER_ARM_LINK = "upper_arm_link"
FOREARM_LINK = "forearm_link"
WRIST_1_LINK = "wrist_1_link"
WRIST_2_LINK = "wrist_2_link"
WRIST_3_LINK = "wrist_3_link"
GRIPPER = "gripper"
LEFT_FINGER = "left_finger"
RIGHT_FINGER = "right_finger"

# -- joints and actuators (an arm actuator has its joint's name) -------------------------
SHOULDER_PAN = "shoulder_pan"
SHOULDER_LIFT = "shoulder_lift"
ELBOW = "elbow"
WRIST_1 = "wrist_1"
WRIST_2 = "wrist_2"
WRIST_3 = "wrist_3"
ARM_JOINTS: tuple[str, ...] = (SHOULDER_PAN, SHOULDER_LIFT, ELBOW, WRIST_1, WRIST_2, WRIST_3)
ARM_ACTUATORS: tuple[str, ...] = ARM_JOINTS

#: Finger slide joints; each is the distance of its pad from the gripper's centre plane.
LEFT_FINGER_JOINT = "left_finger"
RIGHT_FINGER_JOINT = "right_finger"
FINGER_JOINTS: tuple[str, ...] = (LEFT_FINGER_JOINT, RIGHT_FINGER_JOINT)
#: Fixed tendon ``left + right`` = the opening between the pads (m).
OPENING_TENDON = "opening"
#: Position actuator on :data:`OPENING_TENDON`: ``ctrl`` is the target opening (m).
GRIPPER_ACTUATOR = "gripper"
#: Equality keeping the fingers symmetric (``right = left``).
FINGER_COUPLING = "finger_coupling"

# -- geoms and sites ---------------------------------------------------------------------
LEFT_PAD = "left_pad"
RIGHT_PAD = "right_pad"
PADS: tuple[str, ...] = (LEFT_PAD, RIGHT_PAD)
PALM = "palm"
#: Tool centre point: between the pad tips; z = approach, x = finger closing axis.
TCP = "tcp"
FLANGE = "flange"

# -- keyframes ---------------------------------------------------------------------------
HOME = "home"

# -- added by attach_robot ---------------------------------------------------------------
PEDESTAL = "pedestal"
MOUNT = "mount"


def scoped(name: str, prefix: str = PREFIX) -> str:
    """The name of a robot element in a scene the robot was attached to."""
    return f"{prefix}{name}"
