"""Wallbot link protocol, Python twin of lib/link (docs/link-protocol.md).

codec:      frame encode/decode (COBS, CRC-32, HMAC-SHA-256), message classes, Reason, LinkError
transport:  open_transport("serial:PORT_OR_URL" | "tcp:HOST:PORT" | "can:INTERFACE:CHANNEL") -> Transport
can_map:    CAN segmentation of frames, mapped by host_tools/link/wallbot.dbc (cantools)
"""
from host_tools.link.codec import (
    FLAG_MAC,
    IMU_KIND_TILT,
    IMU_KIND_WIRE_DIRECTION,
    IMU_MAGNITUDE_OK,
    TELEM_UNAUTH_ALLOWED,
    MAX_ENCODED,
    MAX_PAYLOAD,
    MAX_RAW,
    MOTORS,
    BATCH_MAX_POINTS,
    BATCH_PERIOD_MS,
    PARAM_RANGES,
    VERSION,
    Ack,
    Auth,
    ClearFaults,
    ConfigGet,
    ConfigSet,
    ConfigValue,
    Decoder,
    Encoder,
    FaultBit,
    ForceBatch,
    Frame,
    ImuSample,
    LinkError,
    Message,
    MsgType,
    Param,
    Ping,
    Pong,
    Reason,
    ReplayWindow,
    SafeHold,
    State,
    Telemetry,
    is_command,
)
from host_tools.link.transport import Transport, open_transport

__all__ = [name for name in dir() if not name.startswith("_")]
