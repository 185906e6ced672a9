"""The console's viser page: controls, camera image, 3D scene, plots and status line.

:class:`ConsolePage` builds the page once and then, from its own thread at about 20 Hz
(:meth:`ConsolePage.refresh`), copies the loop's newest snapshot into it; viser sends the
newest value of each element, so a slow browser sees the present, not a backlog. The control
loop never waits for the page.

Inputs go to the loop's :class:`~carote.console.safety.CommandGate` only:

- sliders *longitude*, *latitude*, *radius* set the absolute command (the browser's arrow keys
  move a focused slider); they follow the command when keys or a gamepad change it;
- held keys and a gamepad set rates (:mod:`carote.console.input_mapping`), through the page's
  input script and :class:`~carote.console.input_bridge.InputBridge`, which also sends the
  page's heartbeat and its visibility;
- *enable (dead-man)* must be ticked for any motion; unticking it stops the robot;
- *STOP* (or Escape, or the gamepad's B button) latches a stop and unticks the enable;
- *scenario* loads another built-in scenario (stopped, at its start);
- *reset* puts the robot back at the scenario's start, stopped;
- *record* starts and stops a rosbag2 recording (with ``--record DIR``).

When the last page disconnects, or a page is hidden, the gate drops the enable at once; with no
input message for ``command_timeout_s`` (a frozen page) the command goes stale.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from carote.console.status_line import StatusContext, status_line

if TYPE_CHECKING:
    import viser

    from carote.console.camera import CameraStream
    from carote.console.camera_process import CameraProcess
    from carote.console.input_bridge import InputBridge
    from carote.console.loop import ConsoleLoop, LoopSnapshot
    from carote.console.scene_view import SceneView

__all__ = ["ConsolePage"]

#: Series of the live plots other than the SNS scales.
PLOTS = ("RCM error [mm]", "tip error [mm]", "manipulability", "clearance [m]")

#: Title of the plot of the SNS scale of each level.
SCALES_PLOT = "SNS scale of each level"

#: Levels of the SNS plot (by priority, highest first).
SCALE_LEVELS = 4

#: The 3D scene moves every this many refreshes (10 Hz). Measured here: at 20 Hz, viser's
#: handling of the 30 pose updates held the interpreter lock long enough to make the control
#: loop's longest period 17-26 ms; at 10 Hz it stayed under 12.5 ms.
SCENE_EVERY = 2

#: Samples kept in the plots (at the page's refresh rate).
PLOT_WINDOW = 200

#: Colours of the SNS levels' series.
LEVEL_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")


class ConsolePage:
    """The page of one console session on a running ``viser.ViserServer``."""

    def __init__(
        self,
        server: viser.ViserServer,
        loop: ConsoleLoop,
        camera: CameraStream | CameraProcess | None,
        record_dir: Path | None = None,
        bridge: InputBridge | None = None,
        scenarios: tuple[str, ...] = (),
        on_scenario: Callable[[str], None] | None = None,
    ) -> None:
        """Build the controls, the image, the plots and the scene.

        Args:
            server: The viser server (bound to 127.0.0.1 unless told otherwise).
            loop: The control loop.
            camera: The camera stream (``None``: no image).
            record_dir: Folder under which the record toggle creates recordings.
            bridge: The input bridge of the keys, gamepad and heartbeat (``None``: no input
                script; a replay).
            scenarios: Names the scenario selector offers (empty: no selector).
            on_scenario: Called with the chosen name (in a viser callback thread).
        """
        self.server, self.loop, self.camera = server, loop, camera
        self.record_dir = record_dir
        self.bridge = bridge
        self._recording_index = 0
        self._history: deque[tuple[float, ...]] = deque(maxlen=PLOT_WINDOW)
        self._clients = 0
        self._lock = threading.Lock()
        self._pushed: tuple[float, float, float] | None = None
        self._refreshes = 0
        self._shown = -1  # the camera frame shown
        self._period: Any = None  # the loop's period statistics, renewed once a second
        limits = loop.params.limits
        start = loop.gate.decide(loop.clock(), 0.0).command
        gui = server.gui
        gui.configure_theme(control_width="large")
        # STOP and the enable come first, so that no changing text above moves them.
        self.stop_button = gui.add_button("STOP", color="red")
        self.enable = gui.add_checkbox("enable (dead-man)", False)
        self.reset_button = gui.add_button("reset")
        self.scenario = (
            gui.add_dropdown("scenario", scenarios, initial_value=loop.scenario.name)
            if scenarios and loop.scenario.name in scenarios
            else None
        )
        self.longitude = gui.add_slider("longitude [deg]", -180.0, 360.0, 0.5, start.longitude_deg)
        bound = limits.latitude_max_deg
        self.latitude = gui.add_slider("latitude [deg]", -bound, bound, 0.5, start.latitude_deg)
        self.radius = gui.add_slider(
            "radius [m]", limits.radius_min_m, limits.radius_max_m, 0.01, start.radius_m
        )
        if bridge is not None:
            from carote.console.input_script import input_frame_html

            gui.add_markdown("keys (held): A/D longitude, W/S latitude, Q/E radius, Esc STOP")
            self.input_frame = gui.add_html(input_frame_html(bridge.port))
        self.record = gui.add_checkbox("record", False, disabled=record_dir is None)
        self.status = gui.add_markdown("**status:** starting")
        self.image = (
            gui.add_image(np.zeros((240, 320, 3), dtype=np.uint8), label="eye-in-hand camera")
            if camera is not None
            else None
        )
        self.plots = {
            name: gui.add_uplot(
                (np.zeros(1), np.zeros(1)),
                ({"label": "t [s]"}, {"label": name, "stroke": "#1f77b4"}),
                title=name,
                scales={"x": {"time": False}},
                aspect=3.0,
            )
            for name in PLOTS
        }
        self.scales_plot = gui.add_uplot(
            tuple(np.zeros(1) for _ in range(SCALE_LEVELS + 1)),
            self._level_series(),
            title=SCALES_PLOT,
            scales={"x": {"time": False}},
            aspect=3.0,
        )
        self._on_scenario = on_scenario
        self._connect_inputs()
        self.view = self._build_scene()

    @staticmethod
    def _level_series() -> tuple[Any, ...]:
        levels = [
            {"label": f"level {k + 1}", "stroke": LEVEL_COLOURS[k]} for k in range(SCALE_LEVELS)
        ]
        return ({"label": "t [s]"}, *levels)

    def _build_scene(self) -> SceneView:
        from carote.console.scene_view import SceneView

        return SceneView(self.server, self.loop)

    def attach(self, loop: ConsoleLoop, camera: CameraStream | CameraProcess | None) -> None:
        """Show another loop (a new scenario): the scene is drawn again, the plots restart."""
        self.loop, self.camera = loop, camera
        self._history.clear()
        self.server.scene.reset()
        self.view = self._build_scene()
        self._pushed = None
        self._shown = -1

    # ------------------------------------------------------------------------------ inputs
    def _connect_inputs(self) -> None:
        from carote.teleop import OrbitCommand

        def on_slider(_: Any) -> None:
            values = (
                float(self.longitude.value),
                float(self.latitude.value),
                float(self.radius.value),
            )
            if values == self._pushed:  # the page following the command, not the operator
                return
            self.loop.gate.set_command(OrbitCommand(*values), self.loop.clock())

        for slider in (self.longitude, self.latitude, self.radius):
            slider.on_update(on_slider)
        self.enable.on_update(
            lambda _: self.loop.gate.set_enabled(bool(self.enable.value), self.loop.clock())
        )

        def on_stop(_: Any) -> None:
            self.loop.gate.press_stop()
            self.enable.value = False  # type: ignore[misc]

        self.stop_button.on_click(on_stop)

        def on_reset(_: Any) -> None:
            self.loop.reset()
            self.enable.value = False  # type: ignore[misc]

        self.reset_button.on_click(on_reset)
        if self.scenario is not None:
            selector = self.scenario

            def on_scenario(_: Any) -> None:
                self.enable.value = False  # type: ignore[misc]
                if self._on_scenario is not None and selector.value != self.loop.scenario.name:
                    self._on_scenario(str(selector.value))

            selector.on_update(on_scenario)
        self.record.on_update(lambda _: self._toggle_recording(bool(self.record.value)))

        def connected(_: Any) -> None:
            with self._lock:
                self._clients += 1

        def disconnected(_: Any) -> None:
            with self._lock:
                self._clients -= 1
                alone = self._clients <= 0
            if alone:
                self.loop.gate.connection_lost("page lost")

        self.server.on_client_connect(connected)
        self.server.on_client_disconnect(disconnected)

    def released(self, why: str) -> None:
        """The bridge dropped the enable (STOP, page hidden, page lost): untick it on the page."""
        if self.enable.value:
            self.enable.value = False  # type: ignore[misc]

    def _toggle_recording(self, on: bool) -> None:
        from carote.recording import RosbagRecorder

        if on and self.record_dir is not None:
            self._recording_index += 1
            stamp = time.strftime("%Y%m%d-%H%M%S")
            path = self.record_dir / f"console-{stamp}-{self._recording_index}"
            previous = self.loop.set_recorder(RosbagRecorder(path, self.loop.robot))
        else:
            previous = self.loop.set_recorder(None)
        if previous is not None:
            previous.close()

    # ----------------------------------------------------------------------------- refresh
    def _follow_command(self, snapshot: LoopSnapshot) -> None:
        """Move the sliders to the command when something else than them changed it."""
        c = snapshot.decision.command
        shown = (float(self.longitude.value), float(self.latitude.value), float(self.radius.value))
        lon_off = abs((shown[0] - c.longitude_deg + 180.0) % 360.0 - 180.0) > 0.26
        if lon_off or abs(shown[1] - c.latitude_deg) > 0.26 or abs(shown[2] - c.radius_m) > 0.006:
            lon = c.longitude_deg if lon_off else shown[0]
            self._pushed = (lon, c.latitude_deg, c.radius_m)
            self.longitude.value = lon  # type: ignore[misc]
            self.latitude.value = c.latitude_deg  # type: ignore[misc]
            self.radius.value = c.radius_m  # type: ignore[misc]

    def _sample(self, snapshot: LoopSnapshot) -> tuple[float, ...]:
        d = snapshot.diagnostics
        nan = float("nan")
        if d is None:
            return (snapshot.time_s, *([nan] * (len(PLOTS) + SCALE_LEVELS)))
        clearance = nan if d.min_clearance_m is None else d.min_clearance_m
        scales = list(d.task_scales[:SCALE_LEVELS])
        scales += [nan] * (SCALE_LEVELS - len(scales))
        return (
            snapshot.time_s,
            d.rcm_error_m * 1e3,
            d.tip_error_m * 1e3,
            d.manipulability,
            clearance,
            *scales,
        )

    def refresh(self) -> None:
        """Copy the newest snapshot, image and statistics into the page (the page's thread)."""
        snapshot = self.loop.snapshot
        with self._lock:
            connected = self._clients > 0
        self._history.append(self._sample(snapshot))
        self._refreshes += 1
        with self.server.atomic():
            self.status.content = self.status_line(snapshot, connected)
            camera = self.camera
            if self.image is not None and camera is not None and camera.frames != self._shown:
                rgb = camera.latest_rgb  # a new frame only: viser encodes each one it is given
                if rgb is not None:
                    self._shown = camera.frames
                    self.image.image = rgb
            if self._refreshes % 10 == 0 or len(self._history) < 3:  # plots at about 2 Hz
                history = np.asarray(self._history, dtype=np.float64)
                for k, name in enumerate(PLOTS):
                    self.plots[name].data = (history[:, 0], history[:, k + 1])
                first = 1 + len(PLOTS)
                self.scales_plot.data = (
                    history[:, 0],
                    *(history[:, first + k] for k in range(SCALE_LEVELS)),
                )
            self._follow_command(snapshot)
            if self._refreshes % SCENE_EVERY == 0:
                self.view.update(snapshot)

    def contact_text(self) -> str:
        """The contact alarms: the loop's contact alarm, or a warning where it is off.

        ``contact: <link> (<force> N)`` or ``contacts: none``; with the alarm off, a scenario with
        unseen obstacles says so.
        """
        status = self.loop.contact_status
        if status is not None:
            return status()
        if self.loop.scenario.unseen_obstacles:
            return "contact alarms: off (ConsoleLoop(monitor_contacts=False))"
        return ""

    def status_line(self, snapshot: LoopSnapshot, connected: bool) -> str:
        """The status line (:func:`carote.console.status_line.status_line`)."""
        if self._period is None or self._refreshes % 20 == 0:
            self._period = self.loop.meter.stats()
        line = status_line(
            snapshot,
            StatusContext(
                self._period,
                self.camera.error if self.camera is not None else "",
                None if self.bridge is None else self.bridge.connections,
                self.contact_text(),
            ),
        )
        return line if connected else line + " · no page connected"
