"""Recordings of a run that renders the eye-in-hand camera, and their ROS 1 ``.bag`` export.

A short camera-localized orbit (``[localization] source = "camera"``, 10 Hz, 320x240) is recorded
with ``--record``: every rendered frame must be in ``/camera/image/compressed`` (a JPEG that
decodes to the frame's size) with its ``/camera/camera_info`` (the localizer's own pinhole
matrix), read back with rosbags and with the ``mcap`` reader; the ROS 1 export carries every
message of every topic with the same stamps and values.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")
pytest.importorskip("mujoco")
pytest.importorskip("cv2")

from rosbags.rosbag2 import Reader

from carote.experiments.orbit import parse_scenario, run_orbit
from carote.recording import RecordingError, carote_typestore, export_rosbag1, read_topic_counts
from carote.sim.camera_localization import camera_matrix

RATE_HZ = 10.0
CAMERA_RUN = f"""
[operator]
waypoints = [[180.0, -12.0, 0.5, 0.5], [175.0, -12.0, 0.5, 0.5]]
[target]
position = [1.1, 0.0, 0.30]
[localization]
source = "camera"
rate_hz = {RATE_HZ}
width_px = 320
height_px = 240
"""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("camrec")
    scenario = parse_scenario(CAMERA_RUN, "camera", "camera.toml")
    summary = run_orbit(scenario, out, progress=False, record=out / "bag")
    with np.load(out / "orbit_camera" / "timeseries.npz") as series:
        arrays = {k: series[k] for k in series.files}
    arrays["frames"] = np.asarray(summary["localization"]["frames"])
    return out / "bag", arrays


def _messages(path: Path) -> dict[str, list[tuple[int, Any]]]:
    store = carote_typestore()
    found: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    with Reader(path) as reader:
        for connection, stamp, raw in reader.messages():
            found[connection.topic].append((stamp, store.deserialize_cdr(raw, connection.msgtype)))
    return found


def test_every_rendered_frame_is_recorded_with_its_intrinsics(
    recorded: tuple[Path, dict[str, Any]],
) -> None:
    import cv2

    path, arrays = recorded
    messages = _messages(path)
    steps = len(arrays["t"])
    steps_per_frame = round(1.0 / (RATE_HZ * 0.01))
    frames = -(-steps // steps_per_frame)
    images, infos = messages["/camera/image/compressed"], messages["/camera/camera_info"]
    assert len(images) == len(infos) == frames == int(arrays["frames"])
    expected_ns = [round(k * steps_per_frame * 0.01 * 1e9) for k in range(frames)]
    assert [stamp for stamp, _ in images] == expected_ns
    assert [stamp for stamp, _ in infos] == expected_ns
    for _, image in images[:: max(1, frames // 3)]:
        assert image.format == "jpeg"
        assert image.header.frame_id == "ee"
        pixels = cv2.imdecode(np.asarray(image.data, dtype=np.uint8), cv2.IMREAD_COLOR)
        assert pixels is not None
        assert pixels.shape == (240, 320, 3)
        assert float(pixels.std()) > 5.0  # a rendered scene, not a blank image
    from carote.sim import build_youbot_scene

    scenario = parse_scenario(CAMERA_RUN, "camera", "camera.toml")
    model: Any = build_youbot_scene(scenario.obstacles, scenario.target, 0.002)
    expected_k = camera_matrix(320, 240, float(model.cam("eye_in_hand").fovy[0]))
    _, info = infos[0]
    np.testing.assert_allclose(np.asarray(info.k).reshape(3, 3), expected_k, rtol=1e-12)


def test_the_mcap_reader_sees_the_camera_topics(recorded: tuple[Path, dict[str, Any]]) -> None:
    pytest.importorskip("mcap_ros2")
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path, _ = recorded
    (file,) = path.glob("*.mcap")
    counts: Counter[str] = Counter()
    with file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic == "/camera/image/compressed":
                stamp = decoded.header.stamp
                assert stamp.sec * 1_000_000_000 + stamp.nanosec == message.log_time
                assert bytes(decoded.data[:2]) == b"\xff\xd8"  # a JPEG's start-of-image
    assert counts == Counter(read_topic_counts(path)) - Counter()


def test_the_ros1_export_carries_every_message(
    recorded: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    from rosbags.rosbag1 import Reader as Reader1

    from carote.recording.rosbag1_export import rosbag1_typestore

    path, arrays = recorded
    bag = export_rosbag1(path, tmp_path / "run.bag")
    ros2 = _messages(path)
    store = rosbag1_typestore()
    ros1: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    with Reader1(bag) as reader:
        for connection, stamp, raw in reader.messages():
            ros1[connection.topic].append((stamp, store.deserialize_ros1(raw, connection.msgtype)))
    assert {t: len(m) for t, m in ros1.items()} == {t: len(m) for t, m in ros2.items()}
    for topic in ros2:
        assert [s for s, _ in ros1[topic]] == [s for s, _ in ros2[topic]], topic
    positions = np.asarray([m.position for _, m in ros1["/joint_states"]])
    np.testing.assert_array_equal(positions, arrays["q"])
    (_, first), (_, again) = (
        ros1["/camera/image/compressed"][0],
        ros2["/camera/image/compressed"][0],
    )
    assert bytes(first.data) == bytes(again.data)
    for (_, one), (_, two) in zip(ros1["/orbit/command"], ros2["/orbit/command"], strict=True):
        assert (one.longitude_deg, one.latitude_deg, one.radius_m, one.enabled) == (
            two.longitude_deg,
            two.latitude_deg,
            two.radius_m,
            two.enabled,
        )
    _, diagnostics = ros1["/orbit/diagnostics"][-1]
    assert list(diagnostics.levels) == list(ros2["/orbit/diagnostics"][-1][1].levels)
    with pytest.raises(RecordingError, match="exists already"):
        export_rosbag1(path, bag)
    with pytest.raises(RecordingError, match=r"\.bag"):
        export_rosbag1(path, tmp_path / "run.mcap")
