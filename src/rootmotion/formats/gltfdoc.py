"""glTF (``.glb``, ``.gltf`` with its buffers) as its JSON and buffers, written back with
only one node's translation samplers changed, so that every other node's keys, every other
animation, the names, meshes and skins stay exactly as the file had them (Blender's
exporter resamples every action to the scene's rate and cuts them to its range).

New keys go to new accessors at the end of the first buffer; the old ones stay (unused),
so the file grows by the new keys only.
"""

from __future__ import annotations

import base64
import dataclasses
import json
import os
import struct

import numpy as np

from ..errors import InputError

_COMPONENTS = {5126: "<f4", 5121: "<u1", 5123: "<u2", 5125: "<u4", 5120: "<i1", 5122: "<i2"}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


@dataclasses.dataclass
class Document:
    path: str
    gltf: dict
    buffers: list[bytes]
    binary: bool  # .glb

    def accessor(self, index: int) -> np.ndarray:
        accessor = self.gltf["accessors"][index]
        if "sparse" in accessor or "bufferView" not in accessor:
            raise InputError("a sparse glTF accessor in an animation (not supported)", self.path)
        view = self.gltf["bufferViews"][accessor["bufferView"]]
        dtype = np.dtype(_COMPONENTS[accessor["componentType"]])
        width = _WIDTH[accessor["type"]]
        start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
        stride = view.get("byteStride", dtype.itemsize * width)
        data = self.buffers[view["buffer"]]
        rows = np.ndarray((accessor["count"], width), dtype=dtype, buffer=data, offset=start, strides=(stride, dtype.itemsize))
        return rows.astype(float).reshape(accessor["count"], width) if width > 1 else rows.astype(float).ravel()

    def add_accessor(self, values: np.ndarray, kind: str) -> int:
        """A new float accessor of ``values`` at the end of buffer 0."""
        data = np.ascontiguousarray(values, dtype="<f4").tobytes()
        if not self.buffers:
            self.buffers.append(b"")
            self.gltf.setdefault("buffers", []).append({"byteLength": 0})
        start = (len(self.buffers[0]) + 3) // 4 * 4
        self.buffers[0] = self.buffers[0] + b"\0" * (start - len(self.buffers[0])) + data
        self.gltf["buffers"][0]["byteLength"] = len(self.buffers[0])
        views = self.gltf.setdefault("bufferViews", [])
        views.append({"buffer": 0, "byteOffset": start, "byteLength": len(data)})
        rows = np.asarray(values, dtype=np.float32).reshape(len(values), -1)
        accessors = self.gltf.setdefault("accessors", [])
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(values), "type": kind,
                          "min": rows.min(axis=0).astype(float).tolist(), "max": rows.max(axis=0).astype(float).tolist()})
        return len(accessors) - 1

    def node(self, name: str) -> int | None:
        return next((i for i, n in enumerate(self.gltf.get("nodes", [])) if n.get("name") == name), None)

    def animation_names(self) -> list[str]:
        return [a.get("name", f"animation_{i}") for i, a in enumerate(self.gltf.get("animations", []))]

    def animation_span(self, index: int) -> tuple[float, float]:
        """(first, last) key time of the animation, seconds, from its accessors' bounds."""
        inputs = {s["input"] for s in self.gltf["animations"][index]["samplers"]}
        bounds = [(self.gltf["accessors"][i].get("min", [0])[0], self.gltf["accessors"][i].get("max", [0])[0]) for i in inputs]
        return (min(b[0] for b in bounds), max(b[1] for b in bounds)) if bounds else (0.0, 0.0)

    def frame_rate(self) -> float | None:
        """The rate the keys were made at: the commonest spacing of the animations' key times,
        as frames per second (glTF keys are seconds and say no rate)."""
        steps = []
        for animation in self.gltf.get("animations", []):
            for sampler in animation["samplers"]:
                times = self.accessor(sampler["input"])
                steps.extend(np.diff(times)[np.diff(times) > 1e-6])
        if not steps:
            return None
        rate = 1.0 / np.median(steps)
        return float(round(rate)) if abs(rate - round(rate)) < 0.05 else float(rate)

    def translation_sampler(self, animation: int, node: int) -> dict | None:
        entry = self.gltf["animations"][animation]
        for channel in entry["channels"]:
            if channel["target"].get("node") == node and channel["target"]["path"] == "translation":
                return entry["samplers"][channel["sampler"]]
        return None

    def keys(self, sampler: dict) -> tuple[np.ndarray, np.ndarray]:
        times, values = self.accessor(sampler["input"]), self.accessor(sampler["output"])
        if sampler.get("interpolation") == "CUBICSPLINE":
            values = values.reshape(len(times), 3, -1)[:, 1]  # (in-tangent, value, out-tangent) per key
        return times, values

    def evaluate(self, sampler: dict | None, node: int, times: np.ndarray) -> np.ndarray:
        """(N, 3) the node's translation at ``times`` (cubic splines read as linear between keys)."""
        if sampler is None:
            return np.tile(self.gltf["nodes"][node].get("translation", [0.0, 0.0, 0.0]), (len(times), 1)).astype(float)
        key_times, values = self.keys(sampler)
        if sampler.get("interpolation") == "STEP":
            return values[np.clip(np.searchsorted(key_times, times, side="right") - 1, 0, len(values) - 1)]
        return np.stack([np.interp(times, key_times, values[:, axis]) for axis in range(3)], axis=1)

    def set_translation(self, animation: int, node: int, times: np.ndarray, values: np.ndarray) -> None:
        """The node's translation keys in the animation: new linear keys (times kept where they are the old ones)."""
        sampler = self.translation_sampler(animation, node)
        entry = self.gltf["animations"][animation]
        if sampler is None:
            entry["samplers"].append({"input": 0, "output": 0, "interpolation": "LINEAR"})
            entry["channels"].append({"sampler": len(entry["samplers"]) - 1, "target": {"node": node, "path": "translation"}})
            sampler = entry["samplers"][-1]
            old_times = None
        else:
            old_times = self.accessor(sampler["input"])
        if old_times is None or len(old_times) != len(times) or not np.allclose(old_times, times, atol=1e-7):
            sampler["input"] = self.add_accessor(times, "SCALAR")
        sampler["output"] = self.add_accessor(values, "VEC3")
        sampler["interpolation"] = "LINEAR"


def parse(path: str) -> Document:
    with open(path, "rb") as handle:
        data = handle.read()
    try:
        if data[:4] == b"glTF":
            length = struct.unpack_from("<I", data, 12)[0]
            gltf = json.loads(data[20:20 + length])
            at = 20 + length
            buffers = []
            if at + 8 <= len(data):
                size, kind = struct.unpack_from("<II", data, at)
                if kind == 0x004E4942:  # BIN
                    buffers.append(bytes(data[at + 8:at + 8 + size]))
            return Document(path, gltf, buffers + [_external(path, b) for b in gltf.get("buffers", [])[len(buffers):]], True)
        gltf = json.loads(data)
    except (ValueError, struct.error) as error:
        raise InputError(f"not a readable glTF file ({error})", path) from None
    return Document(path, gltf, [_external(path, b) for b in gltf.get("buffers", [])], False)


def _external(path: str, buffer: dict) -> bytes:
    uri = buffer.get("uri", "")
    if uri.startswith("data:"):
        return base64.b64decode(uri.split(",", 1)[1])
    from urllib.parse import unquote

    try:
        with open(os.path.join(os.path.dirname(path), unquote(uri)), "rb") as handle:
            return handle.read()
    except OSError as error:
        raise InputError(f"cannot read its buffer {uri} ({error.strerror})", path) from None


def write(document: Document, staged: str, target: str) -> list[tuple[str, bytes]]:
    """(path, bytes) of the files that make ``target`` (a .glb, or a .gltf and its first
    buffer as TARGET.bin), ``staged`` being the temporary name of ``target``. Other
    resources a .gltf names by relative path are named from the target's folder."""
    gltf = json.loads(json.dumps(document.gltf))
    if document.binary:
        gltf["buffers"][0].pop("uri", None)
        text = json.dumps(gltf, separators=(",", ":")).encode()
        text += b" " * (-len(text) % 4)
        binary = document.buffers[0] + b"\0" * (-len(document.buffers[0]) % 4) if document.buffers else b""
        chunks = struct.pack("<II", len(text), 0x4E4F534A) + text + (struct.pack("<II", len(binary), 0x004E4942) + binary if binary else b"")
        return [(staged, b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks)]
    source_folder, target_folder = os.path.dirname(os.path.abspath(document.path)), os.path.dirname(os.path.abspath(target))
    bin_name = os.path.splitext(os.path.basename(target))[0] + ".bin"
    for index, buffer in enumerate(gltf.get("buffers", [])):
        if index == 0:
            buffer["uri"] = bin_name
        elif not buffer.get("uri", "data:").startswith("data:"):
            buffer["uri"] = os.path.relpath(os.path.join(source_folder, buffer["uri"]), target_folder)
    for image in gltf.get("images", []):
        if "uri" in image and not image["uri"].startswith("data:"):
            image["uri"] = os.path.relpath(os.path.join(source_folder, image["uri"]), target_folder)
    files = [(staged, json.dumps(gltf, indent=2).encode())]
    if document.buffers:
        files.append((os.path.join(os.path.dirname(staged), bin_name), document.buffers[0]))
    return files
