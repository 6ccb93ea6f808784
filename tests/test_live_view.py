"""``kirispoon sim --foxglove``: a WebSocket client speaking the Foxglove protocol
(``foxglove.sdk.v1``, the SDK's name for the ``foxglove.websocket.v1`` protocol) connects to the live view, subscribes, and receives the board's
status and the plant's truth, JSON under the protocol table's schemas."""
from __future__ import annotations

import json
import struct
import subprocess
import sys
import threading

import pytest
from websockets.sync.client import connect as ws_connect

import host_driver as hd
import protocol as p
from host_driver.console import Console, ConsoleError
from sim_process import sim_process


def _subscribe(url: str, wanted: list[str], count: int = 5) -> dict[str, list]:
    """Speak the Foxglove protocol to ``url``: wait for the ``wanted`` topics' adverts,
    subscribe, and collect ``count`` messages of each as ``(stamp_ns, json)``; also returns
    the adverts under ``"channels"``."""
    with ws_connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
        channels = {}
        while not set(wanted) <= set(channels):
            msg = json.loads(ws.recv(timeout=5))
            if msg["op"] == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sid, "channelId": channels[topic]["id"]}
            for sid, topic in enumerate(wanted)]}))
        got: dict[int, list] = {sid: [] for sid in range(len(wanted))}
        while min(len(v) for v in got.values()) < count:
            frame = ws.recv(timeout=5)
            if isinstance(frame, bytes) and frame[0] == 0x01:  # message data
                sid, stamp = struct.unpack_from("<IQ", frame, 1)
                got[sid].append((stamp, json.loads(frame[13:])))
    return {"channels": channels, **{topic: got[sid] for sid, topic in enumerate(wanted)}}


def test_a_foxglove_client_subscribes_and_receives_the_boards_broadcasts():
    proc = subprocess.Popen([sys.executable, "-m", "firmware_model", "sim", "--serial",
                             "--foxglove", "127.0.0.1:0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith("/dev/")
        url = proc.stderr.readline().split()[-1]
        assert url.startswith("ws://127.0.0.1:")  # loopback by default
        got = _subscribe(url, ["/board/Telemetry", "/truth/plant", "/board/StatusState"])
    finally:
        proc.terminate()
        proc.wait(timeout=5)
        proc.stdout.close()
        proc.stderr.close()
    motion = got["channels"]["/board/StatusMotion"]
    assert motion["encoding"] == "json"
    assert set(json.loads(motion["schema"])["properties"]) == \
        {f.name for f in p.StatusMotion.FIELDS}
    telemetry = [m for _, m in got["/board/Telemetry"]]
    assert set(telemetry[0]) == {f.name for f in p.Telemetry.FIELDS}
    assert all("tension" in m and "squeeze" in m for _, m in got["/truth/plant"])
    assert {m["state"] for _, m in got["/board/StatusState"]} <= {str(s) for s in p.State}
    stamps = [s for s, _ in got["/truth/plant"]]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]  # simulated time runs


def test_the_consoles_watch_serves_what_the_host_receives_to_foxglove():
    """``watch 200 4 --foxglove 127.0.0.1:0`` against ``kirispoon sim --serial``: a client
    receives the telemetry the console prints (same counters) and the status group."""
    lines: list[str] = []
    url = threading.Event()
    with sim_process("--serial") as (target, _), hd.connect(target) as spoon:
        spoon.wait_ready()
        console = Console(spoon, out=lambda text: (lines.append(text),
                                                   text.startswith("foxglove:") and url.set()))
        watch = threading.Thread(target=console.run_line,
                                 args=("watch 200 4 --foxglove 127.0.0.1:0",))
        watch.start()
        assert url.wait(5)
        got = _subscribe(lines[0].split()[-1], ["/board/Telemetry", "/board/StatusMotion"])
        watch.join(10)
    assert not watch.is_alive()
    assert lines[0].startswith("foxglove: ws://127.0.0.1:")
    printed = {int(line[1:].split()[0]) for line in lines if line.startswith("#")}
    received = [m["counter"] for _, m in got["/board/Telemetry"]]
    assert set(received) <= printed and len(received) >= 5
    assert all(set(m) == {"depth", "dx"} for _, m in got["/board/StatusMotion"])


def test_a_watch_asked_for_a_view_at_a_bad_address_says_so():
    with hd.connect("sim:") as spoon:
        spoon.wait_ready()
        with pytest.raises(ConsoleError, match="HOST:PORT"):
            Console(spoon, out=lambda text: None).run_line("watch 10 0.1 --foxglove nowhere")


def test_a_watch_without_the_viewer_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "foxglove", None)  # (import foxglove now fails)
    with hd.connect("sim:") as spoon:
        spoon.wait_ready()
        with pytest.raises(ConsoleError, match=r"kiri-spoon\[viz\]"):
            Console(spoon, out=lambda text: None).run_line("watch 10 0.1 --foxglove")
