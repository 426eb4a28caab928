"""``policy.pt`` without torch: the learner's state dict in torch's file format.

A run folder's ``policy.pt`` is the learner's ``state_dict`` as ``torch.save`` writes it, so
``torch.load(path)`` (``weights_only=True`` included) reads it in any torch session. The
learners themselves (:mod:`bipedrl.control.compensator`) are numpy: importing torch only to
write or read this file was ≈ 1.4 s of CPU in every hybrid run, more than the run's other
imports together. This module writes and reads the subset of the format a state dict needs:

* a zip archive (stored, not compressed) with one top folder holding ``data.pkl``,
  ``data/<key>`` (each tensor's raw little-endian bytes), ``version``, ``byteorder``;
* ``data.pkl``: pickle protocol 2 of a ``collections.OrderedDict`` (with its ``_metadata``
  attribute, the modules' versions) whose tensors are
  ``torch._utils._rebuild_tensor_v2(storage, offset, size, stride, requires_grad, hooks)``
  with the storage a persistent id ``("storage", torch.<Dtype>Storage, key, "cpu", numel)``;
  any other value (a module's extra state: python scalars, lists, dicts) is pickled as is.

Reading accepts files ``torch.save`` wrote (the same layout) and returns numpy arrays in
place of tensors; it refuses any global it does not know (as ``weights_only=True`` does).
"""

from __future__ import annotations

import collections
import io
import pickle
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

# torch's storage class of each dtype, by name (what data.pkl refers to)
_STORAGE = {np.dtype("float64"): "DoubleStorage", np.dtype("float32"): "FloatStorage",
            np.dtype("int64"): "LongStorage", np.dtype("int32"): "IntStorage",
            np.dtype("bool"): "BoolStorage", np.dtype("uint8"): "ByteStorage"}
_DTYPE = {name: dt for dt, name in _STORAGE.items()}
_ALIGN = 64  # torch ≥ 2.4 aligns each tensor's bytes in the archive (.storage_alignment)


class _Global:
    """Stands for a global of torch's (pickled by module and name, never imported)."""

    def __init__(self, module: str, name: str):
        self.module, self.name = module, name

    def __call__(self, *args):  # pickle asks a reduce's callable to be callable
        raise TypeError(f"{self.module}.{self.name} is torch's; it is only written here")


_REBUILD = _Global("torch._utils", "_rebuild_tensor_v2")


class _Storage:
    def __init__(self, key: str, array: np.ndarray):
        self.key, self.array = key, array


class _Tensor:
    def __init__(self, storage: _Storage):
        self.storage = storage


class _Pickler(pickle._Pickler):  # the Python pickler: its save can be overridden
    def __init__(self, file):
        super().__init__(file, protocol=2)
        self.globals_memo: dict[tuple[str, str], int] = {}

    def persistent_id(self, obj):
        if isinstance(obj, _Storage):
            a = obj.array
            return ("storage", _Global("torch", _STORAGE[a.dtype]), obj.key, "cpu", a.size)
        return None

    def reducer_override(self, obj):
        if isinstance(obj, _Tensor):
            a = obj.storage.array
            stride = tuple(s // a.itemsize for s in a.strides)
            return _REBUILD, (obj.storage, 0, a.shape, stride, False, collections.OrderedDict())
        return NotImplemented

    def save(self, obj, save_persistent_id=True):
        if isinstance(obj, _Global):  # GLOBAL by module and name, never imported; once each
            key = (obj.module, obj.name)
            if key in self.globals_memo:
                self.write(self.get(self.globals_memo[key]))
                return
            self.write(pickle.GLOBAL + f"{obj.module}\n{obj.name}\n".encode("ascii"))
            self.memoize(obj)
            self.globals_memo[key] = self.memo[id(obj)][0]
            return
        super().save(obj, save_persistent_id)


def write_state_dict(path: str | Path, state: Mapping[str, object]) -> None:
    """Write ``state`` (name → numpy array, or any plain python value) as ``torch.save``
    would write the same state dict with tensors, its ``_metadata`` attribute (the modules'
    versions, torch's convention) included where it has one. Written to a ``.part`` file
    and renamed, so an interrupted write leaves no half file."""
    path = Path(path)
    metadata = getattr(state, "_metadata", None)
    storages: list[_Storage] = []
    od: collections.OrderedDict = collections.OrderedDict()
    for name, value in state.items():
        if isinstance(value, np.ndarray):
            a = value if value.flags.c_contiguous else np.array(value, order="C")
            if a.dtype not in _STORAGE:
                raise TypeError(f"{name}: dtype {a.dtype} has no torch storage here")
            s = _Storage(str(len(storages)), a.astype(a.dtype.newbyteorder("<"), copy=False))
            storages.append(s)
            od[name] = _Tensor(s)
        else:
            od[name] = value
    od._metadata = collections.OrderedDict(metadata or {})  # type: ignore[attr-defined]
    buf = io.BytesIO()
    _Pickler(buf).dump(od)
    top = path.stem or "archive"
    tmp = path.with_name(path.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as z:
        z.writestr(f"{top}/data.pkl", buf.getvalue())
        z.writestr(f"{top}/byteorder", "little")
        for s in storages:
            _write_aligned(z, f"{top}/data/{s.key}", s.array.tobytes())
        z.writestr(f"{top}/version", "3\n")
    tmp.replace(path)  # a reader never sees half a file


def _write_aligned(z: zipfile.ZipFile, name: str, data: bytes) -> None:
    """One stored member whose data starts at a multiple of 64 bytes in the archive (padding
    in the local header's extra field, as torch does)."""
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_STORED
    assert z.fp is not None  # an open archive
    offset = z.fp.tell() + 30 + len(name.encode())  # the local header is 30 bytes + name
    pad = (-(offset + 4)) % _ALIGN  # an extra record: 2-byte id, 2-byte size, then padding
    info.extra = b"FB" + pad.to_bytes(2, "little") + b"Z" * pad
    z.writestr(info, data)


class _Unpickler(pickle.Unpickler):
    def __init__(self, file, archive: zipfile.ZipFile, top: str):
        super().__init__(file)
        self.archive, self.top = archive, top

    def find_class(self, module: str, name: str):
        if (module, name) == ("torch._utils", "_rebuild_tensor_v2"):
            return _rebuild_tensor
        if module == "torch" and name in _DTYPE:
            return _DTYPE[name]
        if (module, name) == ("collections", "OrderedDict"):
            return collections.OrderedDict
        raise pickle.UnpicklingError(f"policy file refers to {module}.{name}, which a state "
                                     "dict of the learners never holds")

    def persistent_load(self, pid):
        kind, dtype, key, _location, numel = pid
        if kind != "storage" or not isinstance(dtype, np.dtype):
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        raw = self.archive.read(f"{self.top}/data/{key}")
        return np.frombuffer(raw, dtype=dtype.newbyteorder("<"), count=numel)


def _rebuild_tensor(storage: np.ndarray, offset: int, size, stride, requires_grad=False,
                    hooks=None, *_more) -> np.ndarray:
    item = storage.itemsize
    view = np.lib.stride_tricks.as_strided(storage[offset:], shape=tuple(size),
                                           strides=tuple(s * item for s in stride))
    return np.array(view, dtype=storage.dtype.newbyteorder("="))  # a native-order copy


def read_state_dict(path: str | Path) -> Mapping[str, object]:
    """The state dict in ``path`` (written here or by ``torch.save``), tensors as numpy
    arrays. Raises ``ValueError`` for a file that is not such an archive."""
    path = Path(path)
    try:
        z = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise ValueError(f"{path} is not a torch state-dict file (not a zip archive)") from exc
    with z:
        pkl = [n for n in z.namelist() if n.endswith("/data.pkl") and n.count("/") == 1]
        if not pkl:
            raise ValueError(f"{path} holds no data.pkl: not a torch state-dict file")
        top = pkl[0].split("/", 1)[0]
        with z.open(pkl[0]) as f:
            out = _Unpickler(io.BytesIO(f.read()), z, top).load()
    if not isinstance(out, Mapping):
        raise ValueError(f"{path} holds a {type(out).__name__}, not a state dict")
    return out
