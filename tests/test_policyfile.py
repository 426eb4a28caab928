"""policy.pt without torch (bipedrl.recording.policyfile): the same file torch reads and writes."""

from __future__ import annotations

import collections
import pickle
import zipfile

import numpy as np
import pytest
import torch

from bipedrl.recording.policyfile import read_state_dict, write_state_dict


def _state() -> collections.OrderedDict:
    rng = np.random.default_rng(0)
    sd = collections.OrderedDict()
    sd["w"] = rng.normal(size=(5, 4))
    sd["scale"] = np.array(200.0)  # 0-d, as a torch buffer of one number
    sd["transposed"] = rng.normal(size=(3, 2)).T  # not C-contiguous
    sd["counts"] = np.arange(7, dtype=np.int64)
    sd["_extra_state"] = {"since": 3, "mu": [0.5, -1.25], "rng": {"state": 2**127 + 5},
                          "config": {"error_scale": [0.05, 0.05], "p_max": float("inf")}}
    sd["z"] = np.zeros((2, 5, 5))
    sd._metadata = collections.OrderedDict({"": {"version": 1}, "aen": {"version": 1}})
    return sd


def _assert_same(a, b) -> None:
    assert list(a) == list(b)
    for k in a:
        x, y = np.asarray(a[k]) if torch.is_tensor(a[k]) else a[k], b[k]
        if isinstance(x, np.ndarray) or torch.is_tensor(y):
            y = y.numpy() if torch.is_tensor(y) else y
            assert x.shape == y.shape and x.dtype == y.dtype, k
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y, k


def test_torch_reads_what_we_write_with_weights_only(tmp_path):
    sd = _state()
    write_state_dict(tmp_path / "policy.pt", sd)
    back = torch.load(tmp_path / "policy.pt", weights_only=True)
    _assert_same(sd, back)
    assert back._metadata == sd._metadata
    mapped = torch.load(tmp_path / "policy.pt", weights_only=True, mmap=True)  # needs alignment
    _assert_same(sd, mapped)


def test_we_read_what_torch_writes_and_what_we_write(tmp_path):
    sd = _state()
    as_torch = collections.OrderedDict(
        (k, torch.tensor(v) if isinstance(v, np.ndarray) else v) for k, v in sd.items())
    torch.save(as_torch, tmp_path / "torch.pt")
    _assert_same(sd, read_state_dict(tmp_path / "torch.pt"))
    write_state_dict(tmp_path / "ours.pt", sd)
    _assert_same(sd, read_state_dict(tmp_path / "ours.pt"))
    assert not (tmp_path / "ours.pt.part").exists()


def test_each_tensor_starts_at_a_64_byte_boundary(tmp_path):
    write_state_dict(tmp_path / "p.pt", _state())
    with zipfile.ZipFile(tmp_path / "p.pt") as z, open(tmp_path / "p.pt", "rb") as f:
        data = [i for i in z.infolist() if "/data/" in i.filename]
        assert len(data) == 5
        for info in data:
            f.seek(info.header_offset + 26)
            n_name, n_extra = (int.from_bytes(f.read(2), "little") for _ in range(2))
            assert (info.header_offset + 30 + n_name + n_extra) % 64 == 0, info.filename


def test_bad_files_are_refused_with_a_reason(tmp_path):
    (tmp_path / "text.pt").write_text("not a policy")
    with pytest.raises(ValueError, match="not a zip"):
        read_state_dict(tmp_path / "text.pt")
    with zipfile.ZipFile(tmp_path / "empty.pt", "w") as z:
        z.writestr("x/readme", "no pickle here")
    with pytest.raises(ValueError, match="data.pkl"):
        read_state_dict(tmp_path / "empty.pt")
    torch.save({"f": np.float64}, tmp_path / "global.pt")  # a global a state dict never holds
    with pytest.raises(pickle.UnpicklingError, match="numpy"):
        read_state_dict(tmp_path / "global.pt")
    with pytest.raises(TypeError, match="complex128"):
        write_state_dict(tmp_path / "c.pt", {"c": np.zeros(2, dtype=complex)})
