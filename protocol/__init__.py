"""The Kiri-Spoon wire protocol: typed messages, serial framing, CAN mapping, register map.

No I/O and no clock live here. ``firmware_model`` and ``host_driver`` both import it; a third
party can speak it from ``protocol/SPEC.md`` and ``protocol/kirispoon.dbc`` alone.
"""
from . import params
from .can import DEFAULT_NODE_ID, arbitration_id, decode_can, encode_can, split_id
from .enums import ALL_FAULTS, ActiveLimit, Fault, NackReason, State, StatusFlag
from .errors import (CrcError, FieldError, FrameError, LengthError, ProtocolError,
                     UnknownMessageError, VersionError)
from .framing import (CRC_CHECK, MAX_ENCODED, PROTOCOL_VERSION, Deframer, crc16, decode_body,
                      encode, encode_raw)
from .messages import *  # noqa: F401,F403  (the message classes)
from .messages import (STATUS_GROUP, Message, as_float32, decode_payload, encode_payload,
                       message_types)
from .version import __version__

DBC_PATH = __import__("pathlib").Path(__file__).with_name("kirispoon.dbc")
