"""Link frames over classic CAN: segmentation and reassembly, mapped by wallbot.dbc.

Each link frame (its wire bytes: COBS + 0x00; the leading 0x00 of the byte
stream is not sent, segment 0 marks the start) is cut into 6-byte segments, one
8-byte CAN frame each, sent under the CAN id the DBC gives its message type and
sender. Bytes 0-1 (SegIndex 11 bits, Transfer 4 bits, Last 1 bit) let the
receiver detect a lost, repeated or reordered segment (Reason.BAD_SEGMENT);
the frame's own CRC-32 (and MAC) cover the contents. The last segment is padded
with 0x00, which cannot occur inside COBS data, so the frame ends at its first 0x00.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cantools

from host_tools.link.codec import MAX_ENCODED, LinkError, MsgType, Reason

DBC_PATH = Path(__file__).with_name("wallbot.dbc")
SEGMENT_DATA_BYTES = 6
NODES = ("HOST", "CONTROLLER")

_db = cantools.database.load_file(DBC_PATH)


def message_for(node: str, msg_type: MsgType) -> cantools.database.Message:
    """The DBC message that carries msg_type when node sends it."""
    return _db.get_message_by_name(f"{node.capitalize()}_{MsgType(msg_type).name}")


def decode_type(frame_id: int) -> tuple[str, MsgType] | None:
    """(sender node, message type) of a CAN id in the DBC, or None for foreign traffic."""
    try:
        msg = _db.get_message_by_frame_id(frame_id)
    except KeyError:
        return None
    node, _, type_name = msg.name.partition("_")
    return node.upper(), MsgType[type_name]


def segment(node: str, msg_type: MsgType, wire: bytes, transfer: int) -> list[tuple[int, bytes]]:
    """(CAN id, 8 data bytes) for each segment of one link frame's wire bytes."""
    msg = message_for(node, msg_type)
    wire = wire.lstrip(b"\x00")  # the leading delimiter (COBS data holds no 0x00)
    chunks = [wire[i:i + SEGMENT_DATA_BYTES] for i in range(0, len(wire), SEGMENT_DATA_BYTES)]
    out = []
    for idx, chunk in enumerate(chunks):
        chunk = chunk.ljust(SEGMENT_DATA_BYTES, b"\x00")
        signals = {"SegIndex": idx, "Transfer": transfer & 0xF, "Last": int(idx == len(chunks) - 1)}
        signals.update({f"Data{k}": chunk[k] for k in range(SEGMENT_DATA_BYTES)})
        out.append((msg.frame_id, bytes(msg.encode(signals))))
    return out


@dataclass
class _Partial:
    transfer: int
    next_index: int = 0
    data: bytearray = field(default_factory=bytearray)


class Reassembler:
    """Rebuilds link frames from segments, one transfer in flight per CAN id."""

    def __init__(self) -> None:
        self._partial: dict[int, _Partial] = {}
        self._discard: set[int] = set()  # ids whose broken transfer is skipped until the next segment 0

    def push(self, frame_id: int, data: bytes) -> bytes | None:
        """Adds one segment; returns the frame's wire bytes when it completes.
        Raises LinkError(BAD_SEGMENT) when a segment is missing, repeated or out of order, and
        LinkError(BAD_LENGTH), changing nothing, for a frame that is not 8 bytes (no segment)."""
        if len(data) != 8:
            raise LinkError(Reason.BAD_LENGTH, f"id 0x{frame_id:x}: {len(data)} data bytes, a segment has 8")
        sig = _db.get_message_by_frame_id(frame_id).decode(bytes(data))
        idx, transfer, last = int(sig["SegIndex"]), int(sig["Transfer"]), int(sig["Last"])
        chunk = bytes(int(sig[f"Data{k}"]) for k in range(SEGMENT_DATA_BYTES))
        part = self._partial.get(frame_id)
        if idx != 0 and frame_id in self._discard:
            return None  # the rest of a transfer already reported broken
        self._discard.discard(frame_id)
        if idx == 0:
            # a new transfer; one still open on this id lost its tail
            self._partial[frame_id] = _Partial(transfer)
            if part is not None:
                self._partial[frame_id].data += chunk
                self._partial[frame_id].next_index = 1
                if last:
                    self._partial.pop(frame_id)
                raise LinkError(Reason.BAD_SEGMENT, f"id 0x{frame_id:x}: transfer {part.transfer} lost its tail")
            part = self._partial[frame_id]
        elif part is None or idx != part.next_index or transfer != part.transfer:
            self._partial.pop(frame_id, None)
            self._discard.add(frame_id)
            raise LinkError(Reason.BAD_SEGMENT, f"id 0x{frame_id:x}: segment {idx} of transfer {transfer} unexpected")
        part.data += chunk
        part.next_index += 1
        if len(part.data) > MAX_ENCODED + SEGMENT_DATA_BYTES:
            self._partial.pop(frame_id, None)
            self._discard.add(frame_id)
            raise LinkError(Reason.TOO_LONG, f"id 0x{frame_id:x}: segments beyond the largest frame")
        return self._finish(frame_id) if last else None

    def _finish(self, frame_id: int) -> bytes:
        data = bytes(self._partial.pop(frame_id).data)
        end = data.find(b"\x00")
        if end < 0:
            raise LinkError(Reason.BAD_SEGMENT, f"id 0x{frame_id:x}: last segment without the delimiter")
        return data[:end + 1]


# ---- bus load ---------------------------------------------------------------
def _crc15(bits: list[int]) -> int:
    crc = 0
    for b in bits:
        nxt = b ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if nxt:
            crc ^= 0x4599
    return crc


def frame_bits(frame_id: int, data: bytes) -> int:
    """Bits on the bus for one classic CAN data frame with an 11-bit id, bit
    stuffing counted exactly on its real contents (SOF..CRC), plus CRC delimiter,
    ACK slot and delimiter, EOF (7) and the 3-bit interframe space."""
    bits = [0]  # SOF
    bits += [(frame_id >> (10 - i)) & 1 for i in range(11)]
    bits += [0, 0, 0]  # RTR, IDE, r0
    bits += [(len(data) >> (3 - i)) & 1 for i in range(4)]
    for byte in data:
        bits += [(byte >> (7 - i)) & 1 for i in range(8)]
    crc = _crc15(bits)
    bits += [(crc >> (14 - i)) & 1 for i in range(15)]
    stuffed, run, last = 0, 0, None
    for b in bits:
        run = run + 1 if b == last else 1
        last = b
        if run == 5:
            stuffed += 1
            last, run = 1 - b, 1  # the stuff bit is the complement and starts a new run
    return len(bits) + stuffed + 1 + 2 + 7 + 3


def frame_bits_worst(data_len: int) -> int:
    """Worst-case bits of a classic 11-bit-id frame: 34 + 8n stuffable bits, one stuff bit per 4 after the first."""
    stuffable = 34 + 8 * data_len
    return stuffable + (stuffable - 1) // 4 + 13
