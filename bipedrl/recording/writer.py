"""Writes a run's ``metrics.csv`` and ``log.mcap`` from batches of metric rows.

The control loop only copies one float row per step into a buffer (a few µs);
every ``flush_every`` steps the batch goes to this writer, which by default runs
in a child process so that JSON encoding and zstd compression overlap the
simulation instead of adding to its step time. The child ignores SIGINT: on
Ctrl-C the parent catches KeyboardInterrupt, sends what it has, and the child
finishes the MCAP file (footer, summary) and the CSV, so an interrupted run
still leaves every step up to that point. Chunks are small (256 kB) so that even
a hard kill leaves a file whose complete chunks are readable
(:func:`bipedrl.recording.reader.read_topic` tolerates a missing footer).

MCAP layout: JSON messages with JSON Schemas, zstd-compressed chunks; log and
publish times are simulated time in ns; ``/tf`` is ``foxglove.FrameTransforms``
(every link, parent ``world``); ``/scene`` is one ``foxglove.SceneUpdate`` with the
ground and frame-locked link shapes, so the run replays in Foxglove; the
resolved config is the metadata record ``config``.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import queue
import signal
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bipedrl.recording.balance import derive_balance
from bipedrl.recording.columns import COL, METRIC_COLUMNS, PHASES, SUMMARY_COLUMNS, SUPPORTS
from bipedrl.recording.steps import STEP_COLUMNS, is_gait, steps_from_rows
from bipedrl.recording.summary import summarize
from bipedrl.robot.joints import URDF_JOINTS

CHUNK_SIZE = 256 * 1024  # bytes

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


def _stamp(t: float) -> tuple[int, int, int]:
    ns = int(round(t * 1e9))
    return ns, ns // 1_000_000_000, ns % 1_000_000_000


class _Sink:
    """The part that really writes (runs in the child process, or inline)."""

    def __init__(self, out_dir: str, config_yaml: str, scene: dict[str, Any] | None,
                 link_names: list[str], write_mcap: bool, z1_margin: float, dt: float,
                 zmp_error_limit: float, body_urdf: str | None = None, tf_every: int = 10):
        from mcap.writer import CompressionType, Writer

        self.out = Path(out_dir)
        self.z1_margin = z1_margin
        self.zmp_error_limit = zmp_error_limit
        self.dt = dt
        self.episode = -1
        self.episode_rows: list[np.ndarray] = []  # batches of the current episode (summary)
        self.kin = None
        self.tf_every = tf_every
        if body_urdf is not None:  # COM and /tf from the recorded base pose and joints
            from bipedrl.model.kinematics import BodyModel

            self.kin = BodyModel(urdf=body_urdf)
            self.kin_names = list(link_names)
        self.csv = open(self.out / "metrics.csv", "w", buffering=1 << 20)
        self.csv.write(",".join(METRIC_COLUMNS) + "\n")
        cells = ["%.9g"] * len(METRIC_COLUMNS)
        cells[COL["phase"]] = cells[COL["support"]] = "%s"
        self.csv_format = ",".join(cells)  # one C-level formatting call per row
        self.link_names = link_names
        self.mcap = None
        self.nan_text = "nan"
        if write_mcap:
            self.fh = open(self.out / "log.mcap", "wb")
            self.mcap = Writer(self.fh, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
            self.mcap.start(profile="", library="bipedrl")
            self.mcap.add_metadata("config", {"yaml": config_yaml})
            self.channels: dict[str, int] = {}
            for t in TOPICS:
                sid = self.mcap.register_schema(t.schema, "jsonschema",
                                                json.dumps(_topic_schema(t)).encode())
                self.channels[t.name] = self.mcap.register_channel(t.name, "json", sid)
            self.templates = {t.name: t.template() for t in TOPICS}
            for name, topic in (("foxglove.FrameTransforms", "/tf"),
                                ("foxglove.SceneUpdate", "/scene")):
                sid = self.mcap.register_schema(name, "jsonschema",
                                                json.dumps(SCHEMAS[name]).encode())
                self.channels[topic] = self.mcap.register_channel(topic, "json", sid)
            if scene is not None:
                self.mcap.add_message(self.channels["/scene"], 0, json.dumps(scene).encode(), 0)

    def rows(self, batch: np.ndarray) -> None:
        derive_balance(batch, self.z1_margin, self.zmp_error_limit)
        if self.kin is not None:
            self._body(batch)
        ep = int(batch[-1, COL["episode"]])
        if ep != self.episode:
            self.episode, self.episode_rows = ep, []
        self.episode_rows.append(batch[batch[:, COL["episode"]] == ep])
        ip, isu = COL["phase"], COL["support"]
        fmt = self.csv_format
        lines = []
        for r in batch.tolist():
            r[ip] = PHASES[int(r[ip])]  # coded columns are written as words
            r[isu] = SUPPORTS[int(r[isu])]
            lines.append(fmt % tuple(r))
        # a value that does not apply (nan) is an empty cell; no word column contains "nan"
        self.csv.write(("\n".join(lines) + "\n").replace("nan", ""))
        if self.mcap is None:
            return
        add = self.mcap.add_message
        for name, (fmt, cols) in self.templates.items():
            ch = self.channels[name]
            sub = batch[:, cols].tolist()
            for t, vals in zip(batch[:, COL["t"]].tolist(), sub, strict=True):
                ns, sec, nsec = _stamp(t)
                add(ch, ns, (fmt % (sec, nsec, *vals)).replace("nan", "null").encode(), ns)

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
            self.tf(batch[sel, COL["t"]], P, Q)

    def tf(self, t: np.ndarray, P: np.ndarray, Q: np.ndarray) -> None:
        if self.mcap is None:
            return
        ch = self.channels["/tf"]
        for k in range(len(t)):
            ns, sec, nsec = _stamp(float(t[k]))
            tr = [
                {"timestamp": {"sec": sec, "nsec": nsec}, "parent_frame_id": "world",
                 "child_frame_id": name,
                 "translation": dict(zip("xyz", P[k, i].tolist(), strict=True)),
                 "rotation": dict(zip("xyzw", Q[k, i].tolist(), strict=True))}
                for i, name in enumerate(self.link_names)
            ]
            self.mcap.add_message(ch, ns, json.dumps({"transforms": tr}).encode(), ns)

    def close(self, meta: dict[str, Any] | None = None) -> None:
        self.csv.close()
        if self.mcap is not None:
            self.mcap.finish()
            self.fh.close()
        if meta is not None:
            rows = (np.concatenate(self.episode_rows) if self.episode_rows
                    else np.zeros((0, len(METRIC_COLUMNS))))
            pd.DataFrame([summarize(rows, meta, self.dt)], columns=SUMMARY_COLUMNS).to_csv(
                self.out / "summary.csv", index=False)
            if len(rows) and is_gait(rows[:, COL["phase"]]):  # one row per touch-down
                pd.DataFrame(steps_from_rows(rows), columns=STEP_COLUMNS).to_csv(
                    self.out / "steps.csv", index=False)


def _serve(q: mp.Queue, args: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    sink = _Sink(*args)
    meta = None
    try:
        while True:
            try:
                msg = q.get(timeout=1.0)
            except queue.Empty:
                if os.getppid() != parent:  # the parent died: finish what we have
                    break
                continue
            if msg[0] == "close":
                meta = msg[1]
                break
            getattr(sink, msg[0])(*msg[1:])
    finally:
        sink.close(meta)


class RunWriter:
    """Front end used by the control loop; the sink runs in a child process."""

    def __init__(self, out_dir: str | Path, config_yaml: str, link_names: list[str],
                 scene: dict[str, Any] | None = None, write_mcap: bool = True,
                 in_process: bool = False, z1_margin: float = 0.025, dt: float = 0.001,
                 zmp_error_limit: float = 0.02, body_urdf: str | Path | None = None,
                 tf_every: int = 10):
        """``body_urdf``: the plant's URDF; the writer then fills the COM columns and writes
        /tf itself from the rows' base pose and joint angles (``tf_every`` steps apart)."""
        args = (str(out_dir), config_yaml, scene, link_names, write_mcap, z1_margin, dt,
                zmp_error_limit, None if body_urdf is None else str(body_urdf), tf_every)
        self._proc = None
        if in_process:
            self._sink: _Sink | None = _Sink(*args)
        else:
            self._sink = None
            ctx = mp.get_context("fork")
            self._q: mp.Queue = ctx.Queue(maxsize=64)
            self._proc = ctx.Process(target=_serve, args=(self._q, args), daemon=False)
            self._proc.start()

    def _send(self, *msg: Any) -> None:
        if self._sink is not None:
            getattr(self._sink, msg[0])(*msg[1:])
        else:
            self._q.put(msg)

    def rows(self, batch: np.ndarray) -> None:
        if len(batch):
            self._send("rows", np.array(batch))

    def tf(self, t: np.ndarray, P: np.ndarray, Q: np.ndarray) -> None:
        if len(t):
            self._send("tf", np.array(t), np.array(P), np.array(Q))

    def close(self, meta: dict[str, Any] | None = None) -> None:
        """Finish metrics.csv and log.mcap; with ``meta`` (see
        :data:`bipedrl.recording.summary.META_KEYS`) also write summary.csv from the rows of
        the last episode. Safe to call twice."""
        if self._sink is not None:
            self._sink.close(meta)
            self._sink = None
        elif self._proc is not None:
            self._q.put(("close", meta))
            self._proc.join(timeout=300)
            self._proc = None
