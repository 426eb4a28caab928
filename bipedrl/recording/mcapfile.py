"""An MCAP writer that takes a batch of messages per call (the recorder's 7 000 a second).

The ``mcap`` package's ``Writer`` builds a Python record object per message: ≈ 3.4 µs each,
24 µs of every control step for the seven per-step topics, on the core that a second job
of a sweep needs (issue 13). :class:`McapWriter` writes the same file — the MCAP format
(https://mcap.dev/spec), the same records in the same order as that writer with
``chunk_size``, zstd chunks (``zstandard.compress``), CRCs of chunks and summary and every
index — but copies a topic's rendered messages of a whole batch into the chunk in one
compiled call (:meth:`McapWriter.add_messages`, ≈ 0.1 µs a message). Tested byte for byte
against ``mcap.writer.Writer`` and read back by ``mcap.reader`` (``tests/test_mcapfile.py``).

Layout, as that writer lays it out: magic, Header; Metadata records as they are added
(outside chunks); Schema, Channel and Message records in chunks — a chunk is finished as
soon as it holds more than ``chunk_size`` bytes, then its Message Index records (one per
channel, in the order of the channel's first message in the chunk); at :meth:`finish` the
open chunk, Data End (CRC 0), the summary (schemas, channels, statistics, chunk indexes,
attachment indexes (none), metadata indexes, then the summary offsets of those groups),
Footer with the summary's CRC, magic.
"""

from __future__ import annotations

import struct
import zlib
from typing import IO

import numpy as np

from bipedrl.jit import kernel
from bipedrl.recording.reader import MAGIC

# Opcodes (MCAP spec)
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = 1, 2, 3, 4, 5, 6, 7, 8
ATTACHMENT_INDEX, STATISTICS, METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END = (
    0x0A, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F)
_MESSAGE_HEAD = 9 + 2 + 4 + 8 + 8  # opcode, length; channel, sequence, log and publish time


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _str(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def _map(d: dict[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in d.items())
    return struct.pack("<I", len(body)) + body


class McapWriter:
    """Writes an MCAP file to the binary stream ``out`` (see the module)."""

    def __init__(self, out: IO[bytes], chunk_size: int = 1024 * 1024, level: int = 3):
        """``level``: zstd's (3, the ``mcap`` package's, by default)."""
        import zstandard

        self._compress = zstandard.ZstdCompressor(level=level).compress
        self.out = out
        self.chunk_size = chunk_size
        self._schemas: list[bytes] = []  # Schema records, for the summary
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._metadata_count = 0
        self._channel_counts: dict[int, int] = {}  # in the order of their first message
        self._message_count = 0
        self._t0 = self._t1 = 0  # the file's first and last log time
        self._buf = np.empty(chunk_size + (1 << 16), dtype=np.uint8)  # the open chunk
        self._n = 0
        self._idx = np.empty((3, 4096), dtype=np.int64)  # channel, log time, offset of each
        self._m = 0  # messages in the open chunk
        self._state = np.zeros(2, dtype=np.int64)  # chunk bytes, chunk messages (the kernel's)

    # --- records outside the per-step path ----------------------------------------------
    def start(self, profile: str = "", library: str = "bipedrl") -> None:
        self.out.write(MAGIC + _record(HEADER, _str(profile) + _str(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        rec = _record(SCHEMA, struct.pack("<H", sid) + _str(name) + _str(encoding)
                      + struct.pack("<I", len(data)) + data)
        self._schemas.append(rec)
        self._append(rec)
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        cid = len(self._channels) + 1
        rec = _record(CHANNEL, struct.pack("<HH", cid, schema_id) + _str(topic)
                      + _str(message_encoding) + _map(metadata or {}))
        self._channels.append(rec)
        self._append(rec)
        return cid

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        rec = _record(METADATA, _str(name) + _map(data))
        offset = self.out.tell()
        self.out.write(rec)
        self._metadata_count += 1
        self._metadata_indexes.append(_record(METADATA_INDEX, struct.pack("<QQ", offset,
                                                                          len(rec)) + _str(name)))

    def add_message(self, channel_id: int, log_time: int, data: bytes,
                    publish_time: int, sequence: int = 0) -> None:
        self.add_messages(channel_id, np.array([log_time], dtype=np.int64), data,
                          np.array([0, len(data)], dtype=np.int64),
                          np.array([publish_time], dtype=np.int64), sequence)

    # --- the per-step path ----------------------------------------------------------------
    def add_messages(self, channel_id: int, log_times: np.ndarray, text: bytes,
                     offsets: np.ndarray, publish_times: np.ndarray | None = None,
                     sequence: int = 0) -> None:
        """Messages ``text[offsets[k]:offsets[k + 1]]`` of one channel at ``log_times[k]``
        (ns; publish times the same unless given), in order."""
        t = np.ascontiguousarray(log_times, dtype=np.int64)
        k, n = 0, len(t)
        if n == 0:
            return
        pub = t if publish_times is None else np.ascontiguousarray(publish_times, np.int64)
        if t.min() < 0 or pub.min() < 0:
            raise ValueError("MCAP times are unsigned: a negative log or publish time")
        at = np.ascontiguousarray(offsets, dtype=np.int64)
        data = np.frombuffer(text, dtype=np.uint8) if len(text) else np.zeros(1, np.uint8)
        longest = int(np.max(np.diff(at)))
        first = self._message_count == 0
        self._message_count += n
        self._t0 = int(t.min()) if first else min(self._t0, int(t.min()))
        self._t1 = max(self._t1, int(t.max()))
        if channel_id not in self._channel_counts:
            self._channel_counts[channel_id] = 0
        self._channel_counts[channel_id] += n
        while k < n:
            self._room(longest + _MESSAGE_HEAD, n - k)
            self._state[:] = self._n, self._m
            k = _put_messages(self._buf, self._state, self.chunk_size, channel_id, sequence,
                              t, pub, data, at, k, self._idx)
            self._n, self._m = int(self._state[0]), int(self._state[1])
            if self._n > self.chunk_size:
                self._finish_chunk()

    def _room(self, record: int, messages: int) -> None:
        need = max(self.chunk_size, self._n) + record + 1
        if len(self._buf) < need:
            grown = np.empty(max(need, 2 * len(self._buf)), dtype=np.uint8)
            grown[:self._n] = self._buf[:self._n]
            self._buf = grown
        want = self._m + messages
        if self._idx.shape[1] < want:
            grown_idx = np.empty((3, max(want, 2 * self._idx.shape[1])), dtype=np.int64)
            grown_idx[:, :self._m] = self._idx[:, :self._m]
            self._idx = grown_idx

    def _append(self, rec: bytes) -> None:
        """A whole record into the open chunk (schemas, channels)."""
        self._room(len(rec), 0)
        self._buf[self._n:self._n + len(rec)] = np.frombuffer(rec, dtype=np.uint8)
        self._n += len(rec)
        if self._n > self.chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        """Write the open chunk and its message indexes (nothing without a message)."""
        if self._m == 0:
            return
        data = self._buf[:self._n].tobytes()
        ch, t, off = (a[:self._m] for a in self._idx)
        t_start, t_end = int(t.min()), max(0, int(t.max()))
        packed = self._compress(data)
        chunk = _record(CHUNK, struct.pack("<QQQI", t_start, t_end, len(data), zlib.crc32(data))
                        + _str("zstd") + struct.pack("<Q", len(packed)) + packed)
        start = self.out.tell()
        self.out.write(chunk)
        index_start = start + len(chunk)
        indexes: list[bytes] = []
        offsets: dict[int, int] = {}
        order = dict.fromkeys(ch.tolist())  # channels in the order of their first message
        for c in order:
            sel = ch == c
            pairs = np.empty((int(sel.sum()), 2), dtype="<u8")
            pairs[:, 0], pairs[:, 1] = t[sel], off[sel]
            offsets[c] = index_start + sum(len(r) for r in indexes)
            indexes.append(_record(MESSAGE_INDEX, struct.pack("<HI", c, pairs.nbytes)
                                   + pairs.tobytes()))
        index = b"".join(indexes)
        self.out.write(index)
        self._chunk_indexes.append(_record(
            CHUNK_INDEX, struct.pack("<QQQQI", t_start, t_end, start, len(chunk),
                                     10 * len(offsets))
            + b"".join(struct.pack("<HQ", c, o) for c, o in offsets.items())
            + struct.pack("<Q", len(index)) + _str("zstd")
            + struct.pack("<QQ", len(packed), len(data))))
        self._n = self._m = 0

    def finish(self) -> None:
        """The open chunk, Data End, the summary and the footer (the stream stays open)."""
        self._finish_chunk()
        self.out.write(_record(DATA_END, struct.pack("<I", 0)))
        summary_start = self.out.tell()
        groups = [
            (SCHEMA, b"".join(self._schemas)),
            (CHANNEL, b"".join(self._channels)),
            (STATISTICS, _record(STATISTICS, struct.pack(
                "<QHIIIIQQI", self._message_count, len(self._schemas), len(self._channels), 0,
                self._metadata_count, len(self._chunk_indexes), self._t0, self._t1,
                10 * len(self._channel_counts))
                + b"".join(struct.pack("<HQ", c, k) for c, k in self._channel_counts.items()))),
            (CHUNK_INDEX, b"".join(self._chunk_indexes)),
            (ATTACHMENT_INDEX, b""),
            (METADATA_INDEX, b"".join(self._metadata_indexes)),
        ]
        summary, offsets, at = b"", b"", summary_start
        for op, body in groups:
            offsets += _record(SUMMARY_OFFSET, struct.pack("<BQQ", op, at, len(body)))
            summary += body
            at += len(body)
        offset_start = summary_start + len(summary)
        summary += offsets
        crc = zlib.crc32(struct.pack("<BQQQ", FOOTER, 20, summary_start, offset_start),
                         zlib.crc32(summary))
        self.out.write(summary)
        self.out.write(_record(FOOTER, struct.pack("<QQI", summary_start, offset_start, crc)))
        self.out.write(MAGIC)


@kernel
def _put_messages(buf, state, limit, channel, sequence, t, pub, data, at, k0,
                  idx):  # pragma: no cover - compiled
    """Message records of messages k0, k0 + 1, … into the chunk ``buf`` (``state``: its bytes
    and messages so far, updated), each message's channel, time and offset into ``idx``, up
    to the first one after which the chunk holds more than ``limit`` bytes; returns the
    index of the next message."""
    n, m = state[0], state[1]
    for k in range(k0, len(t)):
        size = at[k + 1] - at[k]
        idx[0, m], idx[1, m], idx[2, m] = channel, t[k], n
        m += 1
        buf[n] = 5  # MESSAGE
        length = 2 + 4 + 8 + 8 + size
        for i in range(8):
            buf[n + 1 + i] = (length >> (8 * i)) & 0xFF
        buf[n + 9] = channel & 0xFF
        buf[n + 10] = (channel >> 8) & 0xFF
        for i in range(4):
            buf[n + 11 + i] = (sequence >> (8 * i)) & 0xFF
        tk, pk = t[k], pub[k]
        for i in range(8):
            buf[n + 15 + i] = (tk >> (8 * i)) & 0xFF
            buf[n + 23 + i] = (pk >> (8 * i)) & 0xFF
        n += 31
        a = at[k]
        buf[n:n + size] = data[a:a + size]
        n += size
        if n > limit:
            state[0], state[1] = n, m
            return k + 1
    state[0], state[1] = n, m
    return len(t)
