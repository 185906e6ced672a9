"""The server side of the page's keyboard, gamepad and visibility input: a local websocket.

:class:`InputBridge` listens on its own port (beside viser's) for the messages of the page's
input script (:mod:`carote.console.input_script`), checks them
(:func:`~carote.console.input_mapping.parse_page_input`), maps them to rates
(:func:`~carote.console.input_mapping.rates_of`) and hands them to the loop's
:class:`~carote.console.safety.CommandGate`:

- a visible page's message sets the rates and counts as the page's heartbeat;
- a hidden page's message drops the enable at once (as a lost page does), and is no heartbeat;
- Escape or the gamepad's B button presses STOP;
- a malformed message is refused (the rates go to zero, the page shows why);
- when the last input connection closes, the enable drops.

Only the console's own page may connect from a browser: a connection whose ``Origin`` is not
the page's (``http://<any host>:<page port>``) is refused, so another web page open in the
operator's browser cannot drive the robot. Connections without an ``Origin`` (programs, not
browsers) are accepted, as viser accepts them.
"""

from __future__ import annotations

import json
import re
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from carote.console.input_mapping import (
    PageInput,
    PageInputError,
    RateSettings,
    parse_page_input,
    rates_of,
)

if TYPE_CHECKING:
    from carote.console.safety import CommandGate

__all__ = ["InputBridge"]

#: Longest message accepted [bytes].
MAX_MESSAGE_BYTES = 4096


class InputBridge:
    """A websocket server that turns the page's input messages into gate inputs.

    Attributes:
        port: The port it listens on.
        on_release: Called when the bridge dropped the enable (settable after construction).
        latest: The newest valid message (``None`` before the first).
        messages: Valid messages received.
        opened: Connections opened so far.
    """

    def __init__(
        self,
        gate: Callable[[], CommandGate],
        clock: Callable[[], float],
        host: str = "127.0.0.1",
        settings: RateSettings | None = None,
        on_release: Callable[[str], None] | None = None,
        page_port: int | None = None,
    ) -> None:
        """Start listening (a thread serves the connections).

        Args:
            gate: Returns the gate to feed (the console may swap its loop).
            clock: Wall clock [s] of the gate's inputs.
            host: Address to bind (the page's host).
            settings: Full rates and dead zone.
            on_release: Called with ``"STOP"``, ``"page hidden"`` or ``"page lost"`` when the
                bridge dropped the enable (the page unticks its checkbox).
            page_port: Port of the console's page: browsers are accepted only from it
                (``None``: from any origin).
        """
        from websockets.sync.server import serve
        from websockets.typing import Origin

        self._gate, self._clock = gate, clock
        self.settings = settings or RateSettings()
        self.on_release = on_release
        self.latest: PageInput | None = None
        self.messages = 0
        self._lock = threading.Lock()
        self._connections = 0
        self.opened = 0
        origins: list[Origin | re.Pattern[str] | None] | None = None
        if page_port is not None:
            origins = [re.compile(rf"^https?://[^/]+:{int(page_port)}$"), None]
        self._server = serve(self._serve, host, 0, origins=origins, max_size=MAX_MESSAGE_BYTES)
        self.port = int(self._server.socket.getsockname()[1])
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="carote-input", daemon=True
        )
        self._thread.start()

    def close(self) -> None:
        """Stop listening and close every connection."""
        self._server.shutdown()
        self._thread.join(timeout=5.0)

    @property
    def connections(self) -> int:
        """Open input connections."""
        with self._lock:
            return self._connections

    def _serve(self, connection: Any) -> None:
        with self._lock:
            self._connections += 1
            self.opened += 1
        from websockets.exceptions import ConnectionClosedError

        try:
            for raw in connection:
                self.handle(raw)
        except ConnectionClosedError:  # a broken connection ends like a closed one
            pass
        finally:
            with self._lock:
                self._connections -= 1
                alone = self._connections <= 0
            if alone:
                self._release("page lost")

    def _release(self, why: str) -> None:
        if why == "STOP":
            self._gate().press_stop()
        else:
            self._gate().connection_lost(why)
        if self.on_release is not None:
            self.on_release(why)

    def handle(self, raw: str | bytes) -> None:
        """Apply one message of the input script (public for tests).

        Args:
            raw: The JSON text.
        """
        gate, now = self._gate(), self._clock()
        try:
            page_input = parse_page_input(json.loads(raw))
        except (ValueError, PageInputError) as exc:
            gate.refuse(f"input message refused: {exc}")
            return
        self.latest = page_input
        self.messages += 1
        if page_input.stop:
            self._release("STOP")
            return
        if not page_input.visible:
            self._release("page hidden")
            return
        gate.set_rates(rates_of(page_input, self.settings), now)
