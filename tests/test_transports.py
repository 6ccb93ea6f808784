"""The driver against ``kirispoon sim`` over real ports: pty, socket://, SLCAN, virtual CAN.

The simulator runs paced in real time in its own process (or thread, for the in-process
virtual bus); the tests wait on replies, never on sleeps, and stay short.
"""
from __future__ import annotations

import os
import threading

import can
import cantools
import pytest

import host_driver as hd
import protocol as p
from firmware_model.serve.os_ports import CanBusPort
from firmware_model.serve.server import Server, ServerOptions
from sim_process import sim_process


def _exercise(target: str) -> None:
    with hd.connect(target, reply_timeout=0.2) as spoon:
        assert spoon.info.sheet == "E"
        spoon.wait_ready()
        st = spoon.set_depth(5e-3)
        assert st.depth == pytest.approx(5e-3, abs=50e-6)
        with pytest.raises(hd.InvalidArgument):
            spoon.set_depth(float("nan"))
        assert spoon.get_param("watchdog_timeout") == pytest.approx(0.5)


def test_over_a_raw_pty():
    with sim_process("--serial") as (target, _):
        assert target.startswith("/dev/")
        _exercise(target)


def test_over_socket_url():
    with sim_process("--tcp", "127.0.0.1:0") as (target, _):
        assert target.startswith("socket://127.0.0.1:")
        _exercise(target)


def test_over_slcan_with_python_cans_own_interface():
    with sim_process("--slcan") as (target, _):
        assert target.startswith("can:slcan:/dev/")
        _exercise(target)


def test_over_the_virtual_can_bus_in_process():
    channel = f"ks-{os.getpid()}"
    board_bus = can.Bus(interface="virtual", channel=channel)
    server = Server(ServerOptions(port="can", node_id=1), port=CanBusPort(board_bus))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        _exercise(f"can:virtual:{channel}?node=1")
    finally:
        server.stop()
        thread.join(5)
        server.close()


def test_nothing_answering_raises_no_device_fast():
    import time
    master, slave = os.openpty()
    try:
        t0 = time.monotonic()
        with pytest.raises(hd.NoDevice):
            hd.connect(os.ttyname(slave), reply_timeout=0.05, retries=2)
        assert time.monotonic() - t0 < 1.0
    finally:
        os.close(master)
        os.close(slave)
    with pytest.raises(hd.NoDevice):
        hd.connect("/dev/does-not-exist")


def test_simulator_restart_then_reconnect(tmp_path):
    port_file = tmp_path / "params.bin"
    with sim_process("--tcp", "127.0.0.1:0", "--params", str(port_file)) as (target, proc):
        spoon = hd.connect(target, reply_timeout=0.2)
        spoon.wait_ready()
    # the simulator process is gone: the next call fails with a named error
    with pytest.raises((hd.LinkLost, hd.LinkTimeout, hd.NotConnected)):
        spoon.status()
    host, port = target.removeprefix("socket://").rsplit(":", 1)
    with sim_process("--tcp", f"{host}:{port}", "--params", str(port_file)) as (target2, _):
        assert target2 == target
        spoon._reopen = lambda: hd.open_link(target2)
        assert spoon.reconnect().protocol_version == p.PROTOCOL_VERSION
        assert spoon.wait_ready().state in (hd.State.READY, hd.State.HOLDING)
        spoon.disconnect()


def test_third_party_python_can_and_cantools_only():
    """No project code on the host side: python-can's slcan + cantools with the DBC."""
    db = cantools.database.load_file(str(p.DBC_PATH))
    with sim_process("--slcan") as (target, _):
        channel = target.removeprefix("can:slcan:").split("?")[0]
        bus = can.Bus(interface="slcan", channel=channel, bitrate=500000)
        try:
            def send(name, **signals):
                m = db.get_message_by_name(name)
                bus.send(can.Message(arbitration_id=m.frame_id, data=m.encode(signals),
                                     is_extended_id=False))

            def wait_for(name, timeout=3.0, pred=lambda d: True):
                m = db.get_message_by_name(name)
                import time
                end = time.monotonic() + timeout
                while time.monotonic() < end:
                    f = bus.recv(0.1)
                    if f is not None and f.arbitration_id == m.frame_id:
                        d = db.decode_message(f.arbitration_id, f.data)
                        if pred(d):
                            return d
                raise AssertionError(f"no {name}")

            send("Identify", seq=1, protocol_version=p.PROTOCOL_VERSION)
            reply = wait_for("IdentifyReply")
            assert reply["node_id"] == 1 and reply["sheet"] == ord("E")
            wait_for("StatusState", pred=lambda d: str(d["state"]) in ("READY", "HOLDING"))
            send("SetTelemetry", seq=2, rate=100)
            wait_for("Ack", pred=lambda d: d["seq"] == 2)
            send("SetDepth", seq=3, depth=0.004, speed_limit=0.0)
            wait_for("Ack", pred=lambda d: d["seq"] == 3)
            wait_for("StatusState", pred=lambda d: str(d["state"]) == "HOLDING")
            # holding 4 mm: the sheet's own force (~0.4 N), decoded by the DBC alone
            t = wait_for("Telemetry", pred=lambda d: abs(d["depth"] - 0.004) < 1e-4)
            from firmware_model.kirigami import DEFAULT_SHEET as E  # the expectation only
            assert t["tension"] == pytest.approx(E.force(E.dx_for_depth(0.004)), abs=0.05)
            # cantools itself refuses out-of-range values: the DBC carries the ranges
            with pytest.raises(cantools.database.EncodeError):
                send("SetDepth", seq=4, depth=0.5, speed_limit=0.0)
        finally:
            bus.shutdown()


def test_concurrent_calls_from_several_threads():
    from concurrent.futures import ThreadPoolExecutor
    with sim_process("--serial") as (target, _):
        with hd.connect(target, reply_timeout=0.2) as spoon:
            spoon.wait_ready()
            names = ["grip_force", "watchdog_timeout", "open_depth", "close_depth"]
            expected = {n: spoon.get_param(n) for n in names}

            def worker(name):
                return all(spoon.get_param(name) == expected[name] for _ in range(40))

            with ThreadPoolExecutor(4) as pool:
                assert all(pool.map(worker, names))
            assert spoon.status().faults == hd.Fault.NONE


def test_buffered_port_reads_what_waits_in_one_call_and_loses_nothing():
    """``buffered://`` (python-can's SLCAN reader reads a byte a call): bytes come out in
    order across writes that split a line, the count includes the buffer, and an empty port
    still times out."""
    import tty

    import serial

    from host_driver.transports import can_link  # noqa: F401  (registers buffered://)
    from host_driver.transports.protocol_buffered import BufferedSerial

    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    try:
        port = serial.serial_for_url("buffered://" + os.ttyname(slave), timeout=0.01)
        assert isinstance(port, BufferedSerial)
        os.write(master, b"t0418001122")
        assert port.read(1) == b"t" and port.in_waiting == 10  # the rest is buffered
        os.write(master, b"3344556677\r")
        line = b"t" + b"".join(port.read(1) for _ in range(21))
        assert line == b"t04180011223344556677\r"
        assert port.read(1) == b""  # nothing left: the timeout, not a hang
        os.write(master, b"junk")
        port.read(1)
        port.reset_input_buffer()
        assert port.in_waiting == 0
        port.close()
    finally:
        os.close(master)
        os.close(slave)


def test_the_driver_reads_slcan_through_the_buffered_port():
    with sim_process("--slcan") as (target, _):
        with hd.connect(target, reply_timeout=0.2) as spoon:
            assert type(spoon.link.bus.serialPortOrig).__name__ == "BufferedSerial"
            assert spoon.wait_ready().state is p.State.READY and spoon.status().homed

