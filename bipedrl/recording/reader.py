"""Read a run's ``log.mcap`` back: a topic into a pandas DataFrame, the saved config."""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd

MAGIC = b"\x89MCAP0\r\n"
log = logging.getLogger("bipedrl")


def is_finished(path: str | Path) -> bool:
    """Whether the file ends with MCAP's closing magic (its writer finished it)."""
    p = Path(path)
    with open(p, "rb") as f:
        f.seek(max(0, p.stat().st_size - 8))
        return f.read() == MAGIC


def _messages(path: str | Path, topics: list[str] | None = None) -> Iterator[tuple[str, Any]]:
    """(topic, decoded JSON) for every message, each chunk checked against its CRC; tolerates
    a file cut short by a hard kill (everything before the cut). In a finished file a record
    that does not decode is damage: a warning names it, and the messages after it are left
    out."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    channels: dict[int, str] = {}
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Channel):
                    channels[rec.id] = rec.topic
                elif isinstance(rec, Message):
                    topic = channels.get(rec.channel_id, "")
                    if topics is None or topic in topics:
                        yield topic, json.loads(rec.data)
        except (McapError, EOFError, ValueError) as e:
            if is_finished(path):
                log.warning("%s is damaged (%s): the messages after the damage are left out",
                            path, str(e).splitlines()[0] if str(e) else type(e).__name__)
            return  # truncated: everything before the cut was yielded


def read_topic(path: str | Path, topic: str) -> pd.DataFrame:
    """One topic as a DataFrame: column ``t`` (s) from the message timestamp; list fields
    expand to ``field_0 .. field_n``; nested dicts flatten with ``.``."""
    rows = []
    for _, msg in _messages(path, [topic]):
        row: dict[str, Any] = {}
        ts = msg.pop("timestamp", None)
        if ts is not None:
            row["t"] = ts["sec"] + ts["nsec"] * 1e-9
        for k, v in msg.items():
            if isinstance(v, list) and v and not isinstance(v[0], (dict, str)):
                row.update({f"{k}_{i}": x for i, x in enumerate(v)})
            elif isinstance(v, dict):
                row.update({f"{k}.{kk}": vv for kk, vv in v.items()})
            elif not isinstance(v, list):
                row[k] = v
            else:
                row[k] = v
        rows.append(row)
    return pd.DataFrame(rows)


def topics(path: str | Path) -> dict[str, str]:
    """Topic -> schema name of every channel in the file."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None:
        return {}
    return {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}


