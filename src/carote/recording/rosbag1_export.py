"""A ROS 1 ``.bag`` copy of a CAROTE rosbag2 recording (for ``rosbag play`` and ROS 1 tools).

:func:`export_rosbag1` converts with :func:`rosbags.convert.convert` into ROS 1 (Noetic) message
definitions plus CAROTE's ``carote_msgs`` (the same ``.msg`` text: it is valid ROS 1 too). The
ROS 1 ``std_msgs/Header`` gains its ``seq`` (0); every stamp, name and value is kept. The bag is
written beside ``dst`` under a temporary name and moved into place once complete.
"""

from __future__ import annotations

import os
from pathlib import Path

from rosbags.typesys.store import Typestore

from carote.recording.errors import RecordingError
from carote.recording.messages import CAROTE_MSGS, carote_typestore

__all__ = ["export_rosbag1", "rosbag1_typestore"]


def rosbag1_typestore() -> Typestore:
    """ROS 1 Noetic's standard messages, ``tf2_msgs/TFMessage`` and :data:`CAROTE_MSGS`."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    for name, text in CAROTE_MSGS.items():
        store.register(get_types_from_msg(text, name))
    ros2 = carote_typestore()
    store.register({"tf2_msgs/msg/TFMessage": ros2.fielddefs["tf2_msgs/msg/TFMessage"]})
    return store


def export_rosbag1(src: str | Path, dst: str | Path) -> Path:
    """Write the rosbag2 recording ``src`` as the ROS 1 bag ``dst``.

    Args:
        src: A recording folder (:class:`carote.recording.RosbagRecorder`).
        dst: The ``.bag`` file to create (must not exist).

    Returns:
        ``dst``.

    Raises:
        RecordingError: ``dst`` exists or does not end in ``.bag``, or ``src`` cannot be read.
    """
    from rosbags.convert import ConverterError, convert

    source, target = Path(src), Path(dst)
    if target.suffix != ".bag":
        raise RecordingError(f"ROS 1 export: {str(target)!r} must end in .bag")
    if target.exists():
        raise RecordingError(f"ROS 1 export: {str(target)!r} exists already; name a new file")
    partial = target.with_name(f".{target.name}.partial.bag")
    partial.unlink(missing_ok=True)
    try:
        convert(
            srcs=[source],
            dst=partial,
            dst_storage="mcap",  # unused for ROS 1
            dst_version=9,
            compress=None,
            compress_mode="file",
            default_typestore=None,
            typestore=rosbag1_typestore(),
            exclude_topics=[],
            include_topics=[],
            exclude_msgtypes=[],
            include_msgtypes=[],
        )
    except (ConverterError, OSError) as exc:
        partial.unlink(missing_ok=True)
        raise RecordingError(f"ROS 1 export of {str(source)!r} failed: {exc}") from exc
    os.replace(partial, target)
    return target
