"""CAROTE's own ROS 2 message types (``carote_msgs``), defined from ``.msg`` text.

A ROS 2 user who wants typed access in C++ or rclpy can paste each text into
``carote_msgs/msg/<Name>.msg`` of a package of that name; the recording also carries the
definitions (MCAP schema records), so Foxglove, rerun and ``mcap`` decode them without it.
"""

from __future__ import annotations

from functools import cache

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["CAROTE_MSGS", "CONTACT_STATE", "ORBIT_COMMAND", "ORBIT_DIAGNOSTICS", "carote_typestore"]

#: The operator's orbit command of one control step (eq. 3.6).
ORBIT_COMMAND = """\
# The operator's orbit command: where the camera should be on the sphere about the target.
std_msgs/Header header
float64 longitude_deg   # about the world z axis from the world x axis [deg]
float64 latitude_deg    # from the horizontal plane through the target, positive above [deg]
float64 radius_m        # distance from the target [m]
bool enabled            # the dead-man enable was held (always true for scripted runs)
"""

#: What one control step of the orbit controller saw and did.
ORBIT_DIAGNOSTICS = """\
# Diagnostics of one step of carote.teleop.OrbitController.
std_msgs/Header header
float64 rcm_error_m       # distance of the target from the end effector's sagittal line [m]
float64 tip_error_m       # distance of the end effector from the commanded orbit position [m]
float64 radius_m          # current distance from the end effector to the target [m]
float64 manipulability    # w of the orbit task's position rows
float64 orbit_scale       # SNS scale of the orbit task (NaN when no task was solved)
float64 min_clearance_m   # smallest link-obstacle distance [m] (NaN without obstacles)
float64 self_distance_m   # end-effector to shoulder distance [m] (NaN when the term is off)
string[] levels           # SNS levels solved, highest priority first
float64[] task_scales     # SNS scale of each level
string[] saturated        # commands held at a bound
bool stopped              # the step was a stop (stale command or lost target)
bool command_clamped      # the operator command was clamped into the limits
bool target_lost          # the target was not localized
"""

#: What the contact monitor (eqs. 2.29-2.31) saw in one control step, and the reaction's state.
CONTACT_STATE = """\
# Contact monitoring of one control step: detection, isolation and the reaction.
std_msgs/Header header
bool in_contact           # the detector fired during the step
string phase              # reaction: free, reflex, recovering; "alarm" where nothing reacts
string joint              # isolated joint of the last contact ("" before the first)
string link               # the link that joint moves (the contact link)
float64 detected_s        # time the last contact was detected [s] (NaN before the first)
geometry_msgs/Point point           # its estimated contact point, world [m]
geometry_msgs/Vector3 force         # its estimated force on the robot, world axes [N]
float64 force_n           # the norm of that force [N] (NaN before the first contact)
uint32 mapped_obstacles   # obstacles the reaction has mapped from contacts
float64 removed_speed_mps # speed into the contact the reflex removed from the command [m/s]
"""

#: ``{ROS 2 type name: .msg text}`` of the ``carote_msgs`` package.
CAROTE_MSGS = {
    "carote_msgs/msg/OrbitCommand": ORBIT_COMMAND,
    "carote_msgs/msg/OrbitDiagnostics": ORBIT_DIAGNOSTICS,
    "carote_msgs/msg/ContactState": CONTACT_STATE,
}


@cache
def carote_typestore() -> Typestore:
    """ROS 2 Jazzy's standard messages plus :data:`CAROTE_MSGS` (built once)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for name, text in CAROTE_MSGS.items():
        store.register(get_types_from_msg(text, name))
    return store
