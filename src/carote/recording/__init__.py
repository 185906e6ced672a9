"""Recordings in ROS 2 formats (extra ``record``): rosbag2 directories with MCAP storage.

No ROS installation is needed: :mod:`rosbags` serializes the standard ROS 2 messages (CDR) and
CAROTE's own ``carote_msgs`` types, defined from ``.msg`` text in
:mod:`carote.recording.messages`. ``ros2 bag play``, Foxglove and rerun open the result.
"""

from carote.recording.errors import RecordingError
from carote.recording.messages import CAROTE_MSGS, carote_typestore
from carote.recording.reader import Recording, read_recording
from carote.recording.rosbag import TOPICS, RosbagRecorder, read_topic_counts
from carote.recording.rosbag1_export import export_rosbag1
from carote.recording.sample import CameraFrame, StepSample

__all__ = [
    "CAROTE_MSGS",
    "TOPICS",
    "CameraFrame",
    "Recording",
    "RecordingError",
    "RosbagRecorder",
    "StepSample",
    "carote_typestore",
    "export_rosbag1",
    "read_recording",
    "read_topic_counts",
]
