"""Target strings, as ``connect()``, ``kirispoon console`` and ``kirispoon sim`` spell them.

* a pyserial port or URL: ``/dev/ttyACM0``, ``COM3``, ``socket://127.0.0.1:5000``,
  ``loop://``, ``rfc2217://host:port`` (anything pyserial's ``serial_for_url`` opens);
* ``can:INTERFACE:CHANNEL`` for python-can, options after ``?``:
  ``can:slcan:/dev/pts/7?node=1&bitrate=500000``, ``can:virtual:bench``;
* ``sim:`` for the embedded simulator on simulated time, options after ``?``:
  ``sim:?food=grape&sheet=E``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from urllib.parse import parse_qsl

from ..errors import InvalidArgument
from .base import Link


@dataclass(frozen=True)
class Target:
    kind: str                      #: "serial", "can" or "sim"
    address: str = ""              #: serial URL, or CAN channel
    interface: str = ""            #: python-can interface name
    options: dict = field(default_factory=dict)


def parse_target(target: str) -> Target:
    """Split a target string; raises :class:`InvalidArgument` naming the accepted forms."""
    if not isinstance(target, str) or not target:
        raise InvalidArgument(f"target must be a non-empty string, got {target!r}")
    head, _, query = target.partition("?") if target.startswith(("can:", "sim:")) \
        else (target, "", "")
    options = dict(parse_qsl(query))
    if head.startswith("sim:"):
        return Target("sim", options=options)
    if head.startswith("can:"):
        parts = head.split(":", 2)
        if len(parts) != 3 or not parts[1] or not parts[2]:
            raise InvalidArgument(f"CAN target must be can:INTERFACE:CHANNEL, got {target!r}")
        return Target("can", parts[2], parts[1], options)
    return Target("serial", target)


def open_link(target: str, **options) -> Link:
    """Open the link a target names; ``options`` override the target's query options.

    Serial takes ``baudrate`` only; CAN takes ``node`` (or ``node_id``) and ``bitrate``, and
    hands anything else to ``python-can``'s ``Bus`` (its own error names a bad one); ``sim:``
    takes the embedded simulator's ``sheet``, ``food`` and ``board``. Anything a transport
    does not take raises :class:`InvalidArgument` naming what it does."""
    t = parse_target(target)
    opts = {**t.options, **options}
    if t.kind == "serial":
        from .serial_link import SerialLink
        unknown = set(opts) - {"baudrate"}
        if unknown:
            raise InvalidArgument(f"a serial target takes baudrate only, not "
                                  f"{', '.join(sorted(unknown))}")
        return SerialLink(t.address, **{k: int(v) for k, v in opts.items()})
    if t.kind == "can":
        from .can_link import CanLink
        node = int(opts.pop("node", opts.pop("node_id", 1)))
        bitrate = int(opts.pop("bitrate", 500_000))
        return CanLink(t.interface, t.address, node_id=node, bitrate=bitrate, **opts)
    from .sim_link import EmbeddedLink
    return EmbeddedLink(**opts)
