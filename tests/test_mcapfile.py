"""The recorder's batch MCAP writer writes the file the ``mcap`` package's writer writes."""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from bipedrl.recording.mcapfile import McapWriter


def _session(rng: np.random.Generator, chunk_size: int) -> list[tuple]:
    """A recorder's calls: metadata, schemas, channels, a scene, batches of three topics
    (messages of every size, one larger than a chunk), a sparse topic."""
    calls: list[tuple] = [("metadata", "config", {"yaml": "a: 1\nb: [2, 3]\n"})]
    for i in range(4):
        calls.append(("schema", f"s{i}", "jsonschema", b'{"type": "object"}' * (i + 1)))
    for i in range(4):
        calls.append(("channel", f"/topic{i}", "json", i % 3 + 1))
    calls.append(("message", 4, 0, b'{"entities": []}'))
    t = 0
    for _batch in range(12):
        n = int(rng.integers(1, 300))
        times = t + 1_000_000 * np.arange(n, dtype=np.int64)
        t = int(times[-1]) + 1_000_000
        for ch in (1, 2, 3):
            sizes = rng.integers(0, 400, n)
            if _batch == 5 and ch == 2:
                sizes[n // 2] = 2 * chunk_size  # a message larger than a chunk
            msgs = [bytes(rng.integers(32, 127, s, dtype=np.uint8)) for s in sizes]
            calls.append(("batch", ch, times, msgs))
        calls.append(("message", 4, int(times[0]), b"x" * int(rng.integers(1, 2000))))
    return calls


def _write_library(calls: list[tuple], chunk_size: int) -> bytes:
    f = io.BytesIO()
    w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
    w.start(profile="", library="bipedrl")
    for c in calls:
        if c[0] == "metadata":
            w.add_metadata(c[1], c[2])
        elif c[0] == "schema":
            w.register_schema(c[1], c[2], c[3])
        elif c[0] == "channel":
            w.register_channel(c[1], c[2], c[3])
        elif c[0] == "message":
            w.add_message(c[1], c[2], c[3], c[2])
        else:
            for tk, m in zip(c[2].tolist(), c[3], strict=True):
                w.add_message(c[1], tk, m, tk)
    w.finish()
    return f.getvalue()


def _write_ours(calls: list[tuple], chunk_size: int) -> bytes:
    f = io.BytesIO()
    w = McapWriter(f, chunk_size=chunk_size)
    w.start(profile="", library="bipedrl")
    for c in calls:
        if c[0] == "metadata":
            w.add_metadata(c[1], c[2])
        elif c[0] == "schema":
            assert w.register_schema(c[1], c[2], c[3]) == int(c[1][1:]) + 1
        elif c[0] == "channel":
            w.register_channel(c[1], c[2], c[3])
        elif c[0] == "message":
            w.add_message(c[1], c[2], c[3], c[2])
        else:
            at = np.zeros(len(c[3]) + 1, dtype=np.int64)
            at[1:] = np.cumsum([len(m) for m in c[3]])
            w.add_messages(c[1], c[2], b"".join(c[3]), at)
    w.finish()
    return f.getvalue()


@pytest.mark.parametrize("chunk_size", [4096, 64 * 1024, 1 << 20])
def test_same_bytes_as_the_mcap_package(chunk_size):
    calls = _session(np.random.default_rng(chunk_size), chunk_size)
    ours = _write_ours(calls, chunk_size)
    assert ours == _write_library(calls, chunk_size)


def test_read_back_through_the_summary():
    calls = _session(np.random.default_rng(7), 4096)
    data = _write_ours(calls, 4096)
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    sent = [(c[1], c[2], c[3]) for c in calls if c[0] == "message"]
    for c in calls:
        if c[0] == "batch":
            sent += [(c[1], tk, m) for tk, m in zip(c[2].tolist(), c[3], strict=True)]
    assert summary.statistics.message_count == len(sent)
    assert len(summary.chunk_indexes) > 10
    got = [(ch.id, m.log_time, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]
    assert sorted(got, key=lambda x: (x[1], x[0])) == sorted(sent, key=lambda x: (x[1], x[0]))
    assert [(k, v) for _, r in [(0, m) for m in reader.iter_metadata()]
            for k, v in [(r.name, r.metadata)]] == [("config", calls[0][2])]


def test_a_negative_time_is_refused():
    w = McapWriter(io.BytesIO())
    w.start()
    with pytest.raises(ValueError, match="negative"):
        w.add_messages(1, np.array([-1]), b"x", np.array([0, 1]))
