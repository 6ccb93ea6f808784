"""``kirispoon sim --foxglove``: a WebSocket client speaking the Foxglove protocol
(``foxglove.sdk.v1``, the SDK's name for the ``foxglove.websocket.v1`` protocol) connects to the live view, subscribes, and receives the board's
status and the plant's truth, JSON under the protocol table's schemas."""
from __future__ import annotations

import json
import struct
import subprocess
import sys

from websockets.sync.client import connect as ws_connect

import protocol as p


def test_a_foxglove_client_subscribes_and_receives_the_boards_broadcasts():
    proc = subprocess.Popen([sys.executable, "-m", "firmware_model", "sim", "--serial",
                             "--foxglove", "127.0.0.1:0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith("/dev/")
        url = proc.stderr.readline().split()[-1]
        assert url.startswith("ws://127.0.0.1:")  # loopback by default
        with ws_connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
            channels = {}
            while not {"/board/Telemetry", "/truth/plant"} <= set(channels):
                msg = json.loads(ws.recv(timeout=5))
                if msg["op"] == "advertise":
                    channels.update({c["topic"]: c for c in msg["channels"]})
            motion = channels["/board/StatusMotion"]
            assert motion["encoding"] == "json"
            assert set(json.loads(motion["schema"])["properties"]) == \
                {f.name for f in p.StatusMotion.FIELDS}
            subs = {"/board/Telemetry": 1, "/truth/plant": 2, "/board/StatusState": 3}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": sid, "channelId": channels[topic]["id"]}
                for topic, sid in subs.items()]}))
            got: dict[int, list] = {1: [], 2: [], 3: []}
            while min(len(v) for v in got.values()) < 5:
                frame = ws.recv(timeout=5)
                if isinstance(frame, bytes) and frame[0] == 0x01:  # message data
                    sid, stamp = struct.unpack_from("<IQ", frame, 1)
                    got[sid].append((stamp, json.loads(frame[13:])))
        telemetry = [m for _, m in got[1]]
        assert set(telemetry[0]) == {f.name for f in p.Telemetry.FIELDS}
        assert all("tension" in m and "squeeze" in m for _, m in got[2])
        assert {m["state"] for _, m in got[3]} <= {str(s) for s in p.State}
        stamps = [s for s, _ in got[2]]
        assert stamps == sorted(stamps) and stamps[-1] > stamps[0]  # simulated time runs
    finally:
        proc.terminate()
        proc.wait(timeout=5)
        proc.stdout.close()
        proc.stderr.close()
