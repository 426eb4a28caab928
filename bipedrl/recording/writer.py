"""Writes a run's ``metrics.csv`` and ``log.mcap`` from batches of metric rows.

The control loop only copies one float row per step into a buffer (a few µs);
every ``flush_every`` steps the batch goes to this writer, which by default runs
in a child process so that JSON encoding and zstd compression overlap the
simulation instead of adding to its step time. The child ignores SIGINT and
SIGTERM: on Ctrl-C the parent catches KeyboardInterrupt, sends what it has, and
the child finishes the MCAP file (footer, summary) and the CSV, so an interrupted
run still leaves every step up to that point. Chunks are small (256 kB) so that
even a hard kill leaves a file whose complete chunks are readable
(:func:`bipedrl.recording.reader.read_topic` tolerates a missing footer).

Failures (issue 14). A write error (full disk, file-size limit) in the child is
sent back as one line naming the file and the cause, and the child ends; the
parent raises :class:`WriterError` at its next batch or at close, never blocks
on a queue nobody reads, and writes summary.csv itself with status ``error``.
When the parent dies (SIGKILL), the kernel sends the child SIGUSR1 (Linux,
``prctl(PR_SET_PDEATHSIG)``; elsewhere it polls ``os.getppid()``): it finishes
both files at the last whole batch it holds and ends.

MCAP layout: JSON messages with JSON Schemas, zstd-compressed chunks; log and
publish times are simulated time in ns; ``/tf`` is ``foxglove.FrameTransforms``
(every link, parent ``world``); ``/scene`` is one ``foxglove.SceneUpdate`` with the
ground and frame-locked link shapes, so the run replays in Foxglove; the
resolved config is the metadata record ``config``.

Cost (issue 13: on a 2-core machine a sweep's second job needs the core the recorder
uses). A batch's CSV lines and JSON messages are rendered by compiled templates
(:mod:`bipedrl.recording.text`, the bytes of ``%.9g`` / ``%.7g``), its messages go into
the MCAP chunk a topic at a time (:mod:`bipedrl.recording.mcapfile`, the file the ``mcap``
package writes, at zstd level 1), and the COM and /tf come from one Pinocchio call per row
and per frame: ≈ 40 µs a row with the MCAP log, ≈ 14 µs without, against ≈ 143 and ≈ 55
before (a 20-step walk's batches replayed, this machine).
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import logging
import math
import multiprocessing as mp
import os
import queue
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bipedrl.recording.balance import derive_balance
from bipedrl.recording.columns import COL, METRIC_COLUMNS, PHASES, SUMMARY_COLUMNS, SUPPORTS
from bipedrl.recording.steps import STEP_COLUMNS
from bipedrl.recording.summary import SummaryAccumulator, summarize
from bipedrl.recording.text import NSEC, NUMBER, SEC, WORD, RowFormat, Slot
from bipedrl.robot.joints import URDF_JOINTS

log = logging.getLogger("bipedrl")
CHUNK_SIZE = 256 * 1024  # bytes
ZSTD_LEVEL = 1  # 300 MB/s on the recorder's chunks, 1.5× level 3's speed, ratio 5.0 (4.8)

_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}

SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.FrameTransforms": {
        "title": "foxglove.FrameTransforms", "type": "object",
        "properties": {"transforms": {"type": "array", "items": {
            "type": "object", "properties": {
                "timestamp": _TIME, "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"}, "translation": _VEC3,
                "rotation": _QUAT}}}},
    },
    "foxglove.SceneUpdate": {
        "title": "foxglove.SceneUpdate", "type": "object",
        "properties": {"deletions": {"type": "array"}, "entities": {"type": "array", "items": {
            "type": "object", "properties": {
                "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": _TIME, "frame_locked": {"type": "boolean"},
                "cubes": {"type": "array", "items": {"type": "object", "properties": {
                    "pose": _POSE, "size": _VEC3, "color": _COLOR}}},
                "cylinders": {"type": "array", "items": {"type": "object", "properties": {
                    "pose": _POSE, "size": _VEC3, "bottom_scale": {"type": "number"},
                    "top_scale": {"type": "number"}, "color": _COLOR}}},
            }}}},
    },
}


def _array_schema(title: str, fields: dict[str, str]) -> dict[str, Any]:
    kinds = {"n": {"type": "number"}, "a": {"type": "array", "items": {"type": "number"}},
             "s": {"type": "string"}, "sa": {"type": "array", "items": {"type": "string"}}}
    return {"title": title, "type": "object",
            "properties": {"timestamp": _TIME, **{k: kinds[v] for k, v in fields.items()}}}


@dataclass(frozen=True)
class Topic:
    """A per-step topic: a JSON template filled from metric columns."""

    name: str
    schema: str
    fields: dict[str, list[str] | str]  # json key -> metric column(s)
    static: dict[str, Any] | None = None  # constant fields

    def template(self) -> tuple[str, list[int]]:
        parts = ['{"timestamp":{"sec":%d,"nsec":%d}']
        cols: list[int] = []
        for key, src in (self.static or {}).items():
            parts.append(f',"{key}":{json.dumps(src)}')
        for key, src in self.fields.items():
            if isinstance(src, list):
                parts.append(f',"{key}":[' + ",".join(["%.7g"] * len(src)) + "]")
                cols += [COL[c] for c in src]
            else:
                parts.append(f',"{key}":%.7g')
                cols.append(COL[src])
        parts.append("}")
        return "".join(parts), cols

    def row_format(self) -> RowFormat:
        """The message of one row, compiled (nan as JSON ``null``)."""
        fmt, cols = self.template()
        t = COL["t"]
        return RowFormat(fmt, [Slot(SEC, t), Slot(NSEC, t)] + [Slot(NUMBER, c) for c in cols],
                         nan_text="null")


def _paper(prefix: str) -> list[str]:
    return [f"{prefix}_{i}" for i in range(1, 19)]


TOPICS: list[Topic] = [
    Topic("/joint_states", "bipedrl.JointStates",
          {"position": [f"q_{n}" for n in URDF_JOINTS],
           "velocity": [f"qd_{n}" for n in URDF_JOINTS]}, {"name": list(URDF_JOINTS)}),
    Topic("/torques", "bipedrl.Torques", {"tau": _paper("tau"), "n_saturated": "n_saturated"}),
    Topic("/tracking", "bipedrl.TrackingErrors", {"dq": _paper("dq"), "dqd": _paper("dqd")}),
    Topic("/sole_forces", "bipedrl.SoleForces",
          {"left": [f"F{k}_left" for k in range(1, 5)],
           "right": [f"F{k}_right" for k in range(1, 5)],
           "fz_left": "fz_left", "fz_right": "fz_right"}),
    Topic("/zmp", "bipedrl.Zmp",
          {"x": "zmp_x", "y": "zmp_y", "err_x": "zmp_err_x", "err_y": "zmp_err_y",
           "margin": "zmp_margin", "in_safety_zone": "in_safety_zone"}),
    Topic("/com", "bipedrl.Com", {"x": "com_x", "y": "com_y", "z": "com_z"}),
    Topic("/learning", "bipedrl.Learning",
          {"R": "R", "R_hat": "R_hat", "v": "v", "sigma": "sigma"}),
]


def _topic_schema(t: Topic) -> dict[str, Any]:
    kinds = {k: ("a" if isinstance(v, list) else "n") for k, v in t.fields.items()}
    kinds.update({k: "sa" for k in (t.static or {})})
    return _array_schema(t.schema, kinds)


def _stamps(t: np.ndarray) -> np.ndarray:
    """The MCAP log time (ns) of every time ``t`` (s): ``round(t · 10⁹)`` (np.rint rounds half
    to even, as round does)."""
    return np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


class _Sink:
    """The part that really writes (runs in the child process, or inline)."""

    def __init__(self, out_dir: str, config_yaml: str, scene: dict[str, Any] | None,
                 link_names: list[str], write_mcap: bool, z1_margin: float, dt: float,
                 zmp_error_limit: float, body_urdf: str | None = None, tf_every: int = 10,
                 keep_steps: bool = True):
        self.out = Path(out_dir)
        self.z1_margin = z1_margin
        self.zmp_error_limit = zmp_error_limit
        self.dt = dt
        self.episode = -1
        self.keep_steps = keep_steps
        self.episode_summary = SummaryAccumulator(keep_steps)  # the current episode's
        self.kin = None
        self.tf_every = tf_every
        if body_urdf is not None:  # COM and /tf from the recorded base pose and joints
            from bipedrl.model.kinematics import BodyModel

            self.kin = BodyModel(urdf=body_urdf)
            self.kin_names = list(link_names)
        self.csv_path = self.out / "metrics.csv"
        self.mcap_path = self.out / "log.mcap"
        with _io(self.csv_path):
            self.csv = open(self.csv_path, "wb", buffering=1 << 20)
            self.csv.write((",".join(METRIC_COLUMNS) + "\n").encode("ascii"))
        cells = ["%.9g"] * len(METRIC_COLUMNS)
        slots = [Slot(NUMBER, c) for c in range(len(METRIC_COLUMNS))]
        for name, words in (("phase", PHASES), ("support", SUPPORTS)):  # coded: as words
            cells[COL[name]] = "%s"
            slots[COL[name]] = Slot(WORD, COL[name], tuple(words))
        # a value that does not apply (nan) is an empty cell; no word column holds "nan"
        self.csv_format = RowFormat(",".join(cells) + "\n", slots, nan_text="")
        self.link_names = link_names
        self.mcap: Any = None
        if write_mcap:
            with _io(self.mcap_path):
                self._open_mcap(config_yaml, scene)

    def _open_mcap(self, config_yaml: str, scene: dict[str, Any] | None) -> None:
        from bipedrl.recording.mcapfile import McapWriter

        self.fh = open(self.mcap_path, "wb")
        self.mcap = McapWriter(self.fh, chunk_size=CHUNK_SIZE, level=ZSTD_LEVEL)
        self.mcap.start(profile="", library="bipedrl")
        self.mcap.add_metadata("config", {"yaml": config_yaml})
        self.channels: dict[str, int] = {}
        for t in TOPICS:
            sid = self.mcap.register_schema(t.schema, "jsonschema",
                                            json.dumps(_topic_schema(t)).encode())
            self.channels[t.name] = self.mcap.register_channel(t.name, "json", sid)
        self.templates = {t.name: t.row_format() for t in TOPICS}
        self.tf_format = self._tf_template()
        for name, topic in (("foxglove.FrameTransforms", "/tf"),
                            ("foxglove.SceneUpdate", "/scene")):
            sid = self.mcap.register_schema(name, "jsonschema",
                                            json.dumps(SCHEMAS[name]).encode())
            self.channels[topic] = self.mcap.register_channel(topic, "json", sid)
        if scene is not None:
            self.mcap.add_message(self.channels["/scene"], 0, json.dumps(scene).encode(), 0)

    def rows(self, batch: np.ndarray) -> None:
        """Derive the balance (and body) columns of ``batch``, write it to metrics.csv and
        log.mcap; a write error raises :class:`WriterError` naming the file."""
        derive_balance(batch, self.z1_margin, self.zmp_error_limit)
        if self.kin is not None:
            self._body(batch)
        ep = int(batch[-1, COL["episode"]])
        if ep != self.episode:
            self.episode, self.episode_summary = ep, SummaryAccumulator(self.keep_steps)
        self.episode_summary.add(batch[batch[:, COL["episode"]] == ep])
        text, _ = self.csv_format.render(batch)
        with _io(self.csv_path):
            self.csv.write(text)
        if self.mcap is None:
            return
        with _io(self.mcap_path):
            self._mcap_rows(batch)

    def _mcap_rows(self, batch: np.ndarray) -> None:
        assert self.mcap is not None
        stamps = _stamps(batch[:, COL["t"]])
        for name, fmt in self.templates.items():
            text, at = fmt.render(batch)
            self.mcap.add_messages(self.channels[name], stamps, text, at)

    def _body(self, batch: np.ndarray) -> None:
        """COM columns of every row and /tf at every tf_every-th step (by the step index)."""
        assert self.kin is not None
        b = COL["base_x"]
        pos, quat = batch[:, b:b + 3], batch[:, b + 3:b + 7]
        qb = COL[f"q_{URDF_JOINTS[0]}"]
        q = batch[:, qb:qb + 36:2]
        batch[:, COL["com_x"]:COL["com_z"] + 1] = self.kin.com_rows(pos, quat, q)
        k = np.rint(batch[:, COL["t"]] / self.dt).astype(int)
        sel = np.flatnonzero(k % self.tf_every == 0)
        if len(sel) and self.mcap is not None:
            P, Q = self.kin.frames_rows(self.kin_names, pos[sel], quat[sel], q[sel])
            with _io(self.mcap_path):
                self.tf(batch[sel, COL["t"]], P, Q)

    def tf(self, t: np.ndarray, P: np.ndarray, Q: np.ndarray) -> None:
        """/tf messages at times ``t`` (n,): link positions P (n, L, 3) and quaternions xyzw
        Q (n, L, 4), world, rendered by one compiled template (``%.9g``: 1 nm, 10⁻⁹)."""
        if self.mcap is None or len(t) == 0:
            return
        n, L = P.shape[0], P.shape[1]
        if L != len(self.link_names):
            raise ValueError(f"/tf of {L} frames for {len(self.link_names)} link names")
        rows = np.concatenate([np.asarray(t, dtype=float).reshape(n, 1), P.reshape(n, 3 * L),
                               Q.reshape(n, 4 * L)], axis=1)
        text, at = self.tf_format.render(rows)
        self.mcap.add_messages(self.channels["/tf"], _stamps(rows[:, 0]), text, at)

    def _tf_template(self) -> RowFormat:
        """One foxglove.FrameTransforms of the L links from a row [t, P (3 L), Q (4 L)]."""
        parts, slots = [], []
        L = len(self.link_names)
        for i in range(L):
            name = json.dumps(self.link_names[i])
            parts.append('{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"world",'
                         f'"child_frame_id":{name},'
                         '"translation":{"x":%.9g,"y":%.9g,"z":%.9g},'
                         '"rotation":{"x":%.9g,"y":%.9g,"z":%.9g,"w":%.9g}}')
            slots += [Slot(SEC, 0), Slot(NSEC, 0)]
            slots += [Slot(NUMBER, 1 + 3 * i + k) for k in range(3)]
            slots += [Slot(NUMBER, 1 + 3 * L + 4 * i + k) for k in range(4)]
        return RowFormat('{"transforms":[' + ",".join(parts) + "]}", slots, nan_text="null")

    def close(self, meta: dict[str, Any] | None = None) -> dict[str, Any] | None:
        """Finish both files (each is tried even when the other fails) and, with ``meta``,
        write summary.csv; returns the summary row. The first write error is raised after
        both files were tried."""
        first: WriterError | None = None
        for path, finish in ((self.csv_path, self._close_csv), (self.mcap_path,
                                                                  self._close_mcap)):
            try:
                with _io(path):
                    finish()
            except WriterError as e:
                first = first or e
        if first is not None:
            raise first
        if meta is None:
            return None
        acc = self.episode_summary
        row = acc.result(meta, self.dt)
        with _io(self.out / "summary.csv"):
            pd.DataFrame([row], columns=SUMMARY_COLUMNS).to_csv(self.out / "summary.csv",
                                                                index=False)
        steps = acc.steps()
        if steps is not None:  # a gait: one row per touch-down
            with _io(self.out / "steps.csv"):
                pd.DataFrame(steps, columns=STEP_COLUMNS).to_csv(self.out / "steps.csv",
                                                                 index=False)
        elif acc.gait:
            log.warning("%s: not written (the writer was told the run has no gait)",
                        self.out / "steps.csv")
        return row

    def _close_csv(self) -> None:
        if not self.csv.closed:
            try:
                self.csv.close()
            except OSError:
                self.csv.close()  # the buffer that failed is dropped; the file is closed
                raise

    def _close_mcap(self) -> None:
        if self.mcap is not None:
            mcap, self.mcap = self.mcap, None
            try:
                mcap.finish()
            finally:
                self.fh.close()


class WriterError(RuntimeError):
    """metrics.csv, log.mcap or summary.csv could not be written (a full disk, a file-size
    limit, a vanished folder). The message is one line: the file and the cause."""


@contextlib.contextmanager
def _io(path: Path):
    """Turn an OSError while writing ``path`` into a :class:`WriterError` that names it
    (a buffered write error carries no file name of its own)."""
    try:
        yield
    except OSError as e:
        raise WriterError(f"{path}: {e.strerror or e}") from e


PARENT_DIED = signal.SIGUSR1
"""The signal the kernel sends the writer child when its parent dies (Linux, prctl)."""


class _ParentDied(Exception):
    pass


def _on_parent_death(flags: dict[str, bool]) -> None:
    """Ask the kernel for PARENT_DIED when the parent dies (Linux; elsewhere the child polls
    os.getppid() between messages). The handler raises only while the child waits on the
    pipe (a partial message from a killed parent would block that read for ever); while a
    batch is being written it only sets a flag, so no file is left mid-record."""

    def handler(signum, frame):
        flags["died"] = True
        if flags["waiting"]:
            raise _ParentDied

    signal.signal(PARENT_DIED, handler)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(PARENT_DIED), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass


def _serve(q: mp.Queue, report, parent: int, args: tuple) -> None:
    """The child: write every message from ``q`` until ``close`` or the parent's death; a
    write error goes back through ``report`` (one line) and ends the child. Ctrl-C and
    SIGTERM are the parent's to handle: it sends what it has and then ``close``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # The lowest CPU priority: the recorder's batches (≈ 10 ms for 250 rows with the MCAP
    # log since stop 24; ≈ 19 ms of CSV formatting and the COM alone before, measured) overlap
    # the loop only where a core is free. On the shared 2-core machine, with the other core
    # busy, they took the loop's core in 4.4 ms slices after each batch (per-step clock of the
    # bench's hybrid run); the files are the same.
    with contextlib.suppress(OSError):
        os.nice(19)
    flags = {"waiting": False, "died": False}
    _on_parent_death(flags)
    sink: _Sink | None = None
    meta = None
    try:
        if os.getppid() != parent:  # died before prctl took effect
            return
        sink = _Sink(*args)
        while not flags["died"]:
            flags["waiting"] = True
            try:
                msg = q.get(timeout=0.5)
            except queue.Empty:
                if os.getppid() != parent:  # the parent died: finish what we have
                    break
                continue
            finally:
                flags["waiting"] = False
            if msg[0] == "close":
                meta = msg[1]
                break
            getattr(sink, msg[0])(*msg[1:])
        if sink is not None:
            s, sink = sink, None
            report.send(("closed", s.close(meta)))
    except _ParentDied:
        pass
    except WriterError as e:
        report.send(("error", str(e)))
    except Exception as e:  # a bug: still one line for the parent, and the files closed
        report.send(("error", f"writer: {type(e).__name__}: {e}"))
    finally:
        if sink is not None:
            with contextlib.suppress(Exception):
                sink.close(None)


class RunWriter:
    """Front end used by the control loop; the sink runs in a child process.

    A write error in the child (or the child's death) surfaces in the parent as a
    :class:`WriterError` at the next :meth:`rows` or at :meth:`close`, within one batch:
    the parent never blocks on a child that no longer reads. :meth:`close` then writes
    summary.csv itself, with status ``error`` (where its own path is writable)."""

    def __init__(self, out_dir: str | Path, config_yaml: str, link_names: list[str],
                 scene: dict[str, Any] | None = None, write_mcap: bool = True,
                 in_process: bool = False, z1_margin: float = 0.025, dt: float = 0.001,
                 zmp_error_limit: float = 0.02, body_urdf: str | Path | None = None,
                 tf_every: int = 10, keep_steps: bool = True):
        """``body_urdf``: the plant's URDF; the writer then fills the COM columns and writes
        /tf itself from the rows' base pose and joint angles (``tf_every`` steps apart).
        ``keep_steps``: the run may have a gait (steps.csv); False keeps the writer's memory
        at 16 bytes a step (:class:`~bipedrl.recording.summary.SummaryAccumulator`)."""
        args = (str(out_dir), config_yaml, scene, link_names, write_mcap, z1_margin, dt,
                zmp_error_limit, None if body_urdf is None else str(body_urdf), tf_every,
                keep_steps)
        self.out = Path(out_dir)
        self.dt = dt
        self.error: str | None = None
        """The first write error (one line: file and cause), or None."""
        self.summary: dict[str, Any] | None = None
        """The summary row written by :meth:`close` (None before, or when none was written)."""
        self._last_t = math.nan  # simulated time of the last row sent
        self._closed = False
        self._proc = None
        self._sink: _Sink | None = None
        if in_process:
            self._sink = self._guard(lambda: _Sink(*args))
        else:
            ctx = mp.get_context("fork")
            self._q: mp.Queue = ctx.Queue(maxsize=64)
            self._report, child_end = ctx.Pipe(duplex=False)
            self._proc = ctx.Process(target=_serve, args=(self._q, child_end, os.getpid(), args),
                                     daemon=False)
            self._proc.start()
            child_end.close()

    def _guard(self, fn):
        try:
            return fn()
        except WriterError as e:
            self.error = self.error or str(e)
            raise

    def _fail(self, message: str) -> None:
        """The child reported ``message`` or died: stop feeding it (so that neither this call
        nor the interpreter's exit waits on a pipe nobody reads) and raise."""
        self.error = self.error or message
        if self._proc is not None:
            self._q.cancel_join_thread()
            self._q.close()
            self._proc.join(timeout=2.0)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(timeout=2.0)
            self._proc = None
        raise WriterError(self.error)

    def _poll(self) -> tuple[str, Any] | None:
        """A report of the child ("error", text) / ("closed", summary), else None; a child
        gone without a word is an error too."""
        assert self._proc is not None
        try:
            if self._report.poll():
                return self._report.recv()
        except (EOFError, OSError):
            pass
        if not self._proc.is_alive():
            code = self._proc.exitcode
            return "error", f"{self.out / 'metrics.csv'}: the writer process ended (exit {code})"
        return None

    def _send(self, *msg: Any) -> None:
        if self.error is not None:
            raise WriterError(self.error)
        if self._sink is not None:
            self._guard(lambda: getattr(self._sink, msg[0])(*msg[1:]))
            return
        while True:
            r = self._poll()
            if r is not None:
                self._fail(str(r[1]) if r[0] == "error" else "writer closed early")
            try:
                self._q.put(msg, timeout=0.25)
                return
            except queue.Full:
                continue

    def rows(self, batch: np.ndarray) -> None:
        if len(batch):
            self._send("rows", np.array(batch))
            self._last_t = float(batch[-1, COL["t"]])

    def tf(self, t: np.ndarray, P: np.ndarray, Q: np.ndarray) -> None:
        if len(t):
            self._send("tf", np.array(t), np.array(P), np.array(Q))

    def close(self, meta: dict[str, Any] | None = None, timeout: float = 120.0) -> None:
        """Finish metrics.csv and log.mcap; with ``meta`` (see
        :data:`bipedrl.recording.summary.META_KEYS`) also write summary.csv from the rows of
        the last episode (:attr:`summary`). Safe to call twice. After a write error: summary.csv
        with status ``error`` written here, then :class:`WriterError` raised."""
        if self._closed:
            if self.error is not None:
                raise WriterError(self.error)
            return
        self._closed = True
        try:
            if self.error is None:
                self.summary = self._close(meta, timeout)
        except WriterError:
            pass
        if self.error is not None:
            if meta is not None and self.summary is None:
                self.summary = self._error_summary(meta)
            raise WriterError(self.error)

    def _close(self, meta: dict[str, Any] | None, timeout: float) -> dict[str, Any] | None:
        if self._sink is not None:
            sink, self._sink = self._sink, None
            return self._guard(lambda: sink.close(meta))
        if self._proc is None:
            return None
        self._send("close", meta)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            r = self._poll()
            if r is not None and r[0] == "closed":
                self._proc.join(timeout=10.0)
                self._q.close()  # the child read everything: the feeder thread ends now
                self._q.join_thread()
                self._proc = None
                return r[1]
            if r is not None:
                self._fail(str(r[1]))
            time.sleep(0.02)
        self._fail(f"{self.out / 'metrics.csv'}: the writer did not finish in {timeout:g} s")
        return None

    def result(self) -> dict[str, Any]:
        """The run's summary row as summary.csv holds it (as read back), or as :meth:`close`
        made it when summary.csv could not be written."""
        try:
            return {str(k): v for k, v in
                    pd.read_csv(self.out / "summary.csv").iloc[0].to_dict().items()}
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, IndexError):
            return dict(self.summary or {"status": "error"})

    def _error_summary(self, meta: dict[str, Any]) -> dict[str, Any] | None:
        """summary.csv of a run whose recording failed: status ``error``, the simulated time
        that was reached; the per-step measures are empty (the writer had the rows)."""
        row = summarize(np.empty((0, len(METRIC_COLUMNS))), {**meta, "status": "error"},
                        self.dt)
        if math.isfinite(self._last_t):
            row["duration_s"] = self._last_t + self.dt
        try:
            pd.DataFrame([row], columns=SUMMARY_COLUMNS).to_csv(self.out / "summary.csv",
                                                                index=False)
        except OSError as e:
            log.error("%s: %s (summary.csv not written)", self.out / "summary.csv",
                      e.strerror or e)
        return row
