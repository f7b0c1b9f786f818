"""A cache of decoded ground truth, so re-scoring against the same GT only decodes the predictions.

One file per frame holding the sparse GT maps (flat indices + values), the foreground bit of each
pixel and the frame's :class:`~metrics.scoring_plan.ScoringPlan`, named by a digest of the frame's GT
file hashes: a changed GT file gives a new name, so a stale entry can never be served. Layout: an 8-byte little-endian header length, a JSON header naming each
array's dtype, shape and byte offset, then the raw arrays; one read and zero-copy views to load it.
Entries are written atomically.

Finding an entry needs the GT files' content hashes; reading and hashing seven files per frame would cost
more than loading the entry. So the cache also remembers, per frame, which content hashes went with which
file *states* (path, size, mtime, ctime, inode, device — what ``git`` trusts for its index): while no file
of a frame changed state, its hashes are taken from that memo; any write, copy or replace changes ctime,
so a changed file is read and hashed again. The entry itself is still named by content hashes.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from metrics.frame_data import FrameGroundTruth, SparseMap
from metrics.scoring_plan import KINDS, METRIC_MAPS, MapPlan, SceneFlowPlan, ScoringPlan, plan_of

FORMAT_VERSION = "5"


def cache_key(file_hashes: dict[str, str]) -> str:
    digest = hashlib.sha256(f"monosf-gt-cache/{FORMAT_VERSION}\n".encode())
    for name, value in sorted(file_hashes.items()):
        digest.update(f"{name.split('/')[0]}\0{value}\n".encode())
    return digest.hexdigest()


def _pack(arrays: dict[str, np.ndarray]) -> bytes:
    header, blobs, offset = {}, [], 0
    for name, array in arrays.items():
        array = np.ascontiguousarray(array)
        header[name] = {"dtype": array.dtype.str, "shape": list(array.shape), "offset": offset}
        blobs.append(array.tobytes())
        offset += array.nbytes
    head = json.dumps(header).encode()
    return len(head).to_bytes(8, "little") + head + b"".join(blobs)


def _unpack(data: bytes) -> dict[str, np.ndarray]:
    length = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + length])
    base = 8 + length
    out = {}
    for name, entry in header.items():
        dtype = np.dtype(entry["dtype"])
        count = int(np.prod(entry["shape"], dtype=np.int64))
        start = base + entry["offset"]
        out[name] = np.frombuffer(data, dtype=dtype, count=count, offset=start).reshape(entry["shape"])
    return out


class GroundTruthCache:
    def __init__(self, directory: str | os.PathLike) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)

    def state_key(self, files: dict[str, Path]) -> Path | None:
        """Where the memo for ``files`` (label -> path) in their current state lives; None if one is missing.

        Take it *before* reading the files: one changed after that has a newer state than the key, so
        it is hashed again next time rather than trusted.
        """
        digest = hashlib.sha256(f"monosf-gt-state/{FORMAT_VERSION}\n".encode())
        for name, path in sorted(files.items()):
            try:
                st = os.stat(path)
            except OSError:
                return None
            state = (st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino, st.st_dev)
            digest.update(f"{name}\0{os.path.abspath(path)}\0{state}\n".encode())
        return self.directory / "states" / f"{digest.hexdigest()}.json"

    def known_hashes(self, key: Path | None, labels) -> dict[str, str] | None:
        """The content hashes remembered under ``key`` (for exactly ``labels``), or None."""
        try:
            hashes = json.loads(key.read_bytes()) if key is not None else None
        except (OSError, ValueError):
            return None
        return hashes if isinstance(hashes, dict) and sorted(hashes) == sorted(labels) else None

    def remember_hashes(self, key: Path | None, file_hashes: dict[str, str]) -> None:
        """Remember ``file_hashes`` (label -> sha256) under ``key`` from :meth:`state_key`."""
        if key is not None:
            _write_atomic(key, json.dumps(file_hashes, sort_keys=True).encode())

    def _path(self, file_hashes: dict[str, str]) -> Path:
        return self.directory / f"{cache_key(file_hashes)}.gt"

    def load(self, file_hashes: dict[str, str]) -> FrameGroundTruth | None:
        """The cached frame for these GT file hashes, or None."""
        path = self._path(file_hashes)
        try:
            arrays = _unpack(path.read_bytes())
            shape = tuple(int(v) for v in arrays["shape"])
            maps = {
                name[len("index/") :]: SparseMap(arrays[name], arrays["values/" + name[len("index/") :]])
                for name in arrays
                if name.startswith("index/")
            }
            obj_map = None
            if "foreground" in arrays:
                obj_map = np.unpackbits(arrays["foreground"], count=shape[0] * shape[1]).reshape(shape)
            plan = _plan_from(arrays)
        except (OSError, ValueError, KeyError, TypeError):
            return None  # missing or unreadable entry: rebuild it
        return FrameGroundTruth(shape, maps, obj_map, dict(file_hashes), plan)

    def store(self, frame: FrameGroundTruth) -> None:
        plan = plan_of(frame)
        arrays = {"shape": np.array(frame.shape, dtype=np.int64)}
        for name, sparse in frame.maps.items():
            arrays[f"index/{name}"] = sparse.index.astype(np.int32)
            arrays[f"values/{name}"] = sparse.values
        if frame.obj_map is not None:
            arrays["foreground"] = np.packbits(frame.obj_map.reshape(-1) > 0)
        arrays.update(_plan_arrays(plan))
        _write_atomic(self._path(frame.file_hashes), _pack(arrays))


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".entry-", suffix=path.suffix, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _plan_arrays(plan: ScoringPlan) -> dict[str, np.ndarray]:
    arrays = {}
    for (metric, kind), entry in plan.maps.items():
        arrays[f"plan/{metric}/{kind}/foreground"] = entry.foreground
        if entry.in_occ is not None:
            arrays[f"plan/{metric}/{kind}/in_occ"] = entry.in_occ
            arrays[f"plan/{metric}/{kind}/same_as_occ"] = np.array([entry.same_as_occ])
    for kind, entry in plan.scene_flow.items():
        if entry.keep is not None:  # absent: the three maps share their pixels
            arrays[f"plan/SF/{kind}/keep"] = entry.keep
            arrays[f"plan/SF/{kind}/d2_positions"] = entry.d2_positions
            arrays[f"plan/SF/{kind}/fl_positions"] = entry.fl_positions
    return arrays


def _plan_from(arrays: dict[str, np.ndarray]) -> ScoringPlan:
    maps = {}
    for metric in METRIC_MAPS:
        for kind in KINDS:
            prefix = f"plan/{metric}/{kind}/"
            in_occ = arrays.get(prefix + "in_occ")
            same = bool(arrays[prefix + "same_as_occ"][0]) if in_occ is not None else False
            maps[metric, kind] = MapPlan(arrays[prefix + "foreground"], in_occ, same)
    scene_flow = {
        kind: SceneFlowPlan(
            arrays.get(f"plan/SF/{kind}/keep"),
            arrays.get(f"plan/SF/{kind}/d2_positions"),
            arrays.get(f"plan/SF/{kind}/fl_positions"),
        )
        for kind in KINDS
    }
    return ScoringPlan(maps, scene_flow)
