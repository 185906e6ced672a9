"""The page side of the console's keyboard, gamepad and visibility input (HTML and JavaScript).

viser has no keyboard or gamepad events, so the page carries a small script of CAROTE's own: an
``<iframe srcdoc=...>`` added with ``add_html``. A ``srcdoc`` frame has its page's origin, so the
script listens to the whole page's keys (``keydown``/``keyup`` on the parent document, capture
phase; keys typed into a text field are ignored) and to its visibility (Page Visibility API),
and reads the first gamepad (Gamepad API, ``allow="gamepad"``). About 20 times a second, and at
once on any change, it sends what it sees, unmapped, as JSON over a websocket to
:class:`carote.console.input_bridge.InputBridge`::

    {"visible": true, "keys": ["KeyD"], "axes": [0.0, -0.4, 0.0, 0.0], "buttons": [false, ...]}

The mapping to rates (:mod:`carote.console.input_mapping`) is done on the server. Losing the
window's focus releases every key (a key released elsewhere would otherwise stay held).
"""

from __future__ import annotations

import html

__all__ = ["input_frame_html"]

#: Input script; ``__PORT__`` is replaced by the bridge's port.
SCRIPT = """
(function () {
  const PORT = __PORT__;
  let host = window;
  try { if (window.parent.document) { host = window.parent; } } catch (e) { host = window; }
  const doc = host.document;
  const held = new Set();
  const label = document.getElementById("carote-input");
  let socket = null;
  function connect() {
    socket = new WebSocket("ws://" + (host.location.hostname || "127.0.0.1") + ":" + PORT);
    socket.onopen = send;
    socket.onclose = function () { socket = null; setTimeout(connect, 500); };
    socket.onerror = function () {};
  }
  function typing(event) {
    const t = event.target;
    if (!t || !t.tagName) { return false; }
    if (t.tagName === "TEXTAREA" || t.isContentEditable) { return true; }
    return t.tagName === "INPUT" && ["text", "number", "search", "password"].includes(t.type);
  }
  function down(event) { if (!typing(event)) { held.add(event.code); send(); } }
  function up(event) { held.delete(event.code); send(); }
  for (const target of new Set([doc, document])) {
    target.addEventListener("keydown", down, true);
    target.addEventListener("keyup", up, true);
  }
  for (const target of new Set([host, window])) {
    target.addEventListener("blur", function () { held.clear(); send(); });
  }
  doc.addEventListener("visibilitychange", send);
  function gamepad() {
    const nav = host.navigator;
    if (!nav.getGamepads) { return null; }
    for (const pad of nav.getGamepads()) { if (pad && pad.connected) { return pad; } }
    return null;
  }
  function send() {
    const pad = gamepad();
    const state = {
      visible: doc.visibilityState === "visible",
      keys: Array.from(held),
      axes: pad ? Array.from(pad.axes) : [],
      buttons: pad ? Array.from(pad.buttons, function (b) { return b.pressed; }) : [],
    };
    const linked = socket !== null && socket.readyState === 1;
    if (linked) { socket.send(JSON.stringify(state)); }
    label.textContent = (linked ? "input linked" : "input NOT linked (robot held)")
      + " | keys: " + (state.keys.join(" ") || "-")
      + " | gamepad: " + (pad ? pad.id.slice(0, 40) : "none");
  }
  connect();
  setInterval(send, 50);
})();
"""

#: The frame's document; ``__SCRIPT__`` is replaced by :data:`SCRIPT`.
DOCUMENT = """<!doctype html><html><body style="margin:0;font:12px sans-serif;color:#555">
<div id="carote-input">input starting</div><script>__SCRIPT__</script></body></html>"""


def input_frame_html(port: int) -> str:
    """The ``<iframe>`` that runs the input script, talking to the bridge on ``port``.

    Args:
        port: TCP port of the :class:`~carote.console.input_bridge.InputBridge`.

    Returns:
        HTML for ``viser``'s ``gui.add_html``.
    """
    document = DOCUMENT.replace("__SCRIPT__", SCRIPT.replace("__PORT__", str(int(port))))
    return (
        '<iframe title="carote-input" allow="gamepad" '
        'style="width:100%;height:22px;border:0" '
        f'srcdoc="{html.escape(document, quote=True)}"></iframe>'
    )
