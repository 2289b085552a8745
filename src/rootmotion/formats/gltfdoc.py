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
        self.set_channel(animation, node, "translation", times, values)

    def set_channel(self, animation: int, node: int, path: str, times: np.ndarray, values: np.ndarray) -> None:
        entry = self.gltf["animations"][animation]
        sampler = next((entry["samplers"][c["sampler"]] for c in entry["channels"]
                        if c["target"].get("node") == node and c["target"]["path"] == path), None)
        if sampler is None:
            entry["samplers"].append({"input": 0, "output": 0, "interpolation": "LINEAR"})
            entry["channels"].append({"sampler": len(entry["samplers"]) - 1, "target": {"node": node, "path": path}})
            sampler = entry["samplers"][-1]
            old_times = None
        else:
            old_times = self.accessor(sampler["input"])
        if old_times is None or len(old_times) != len(times) or not np.allclose(old_times, times, atol=1e-7):
            sampler["input"] = self.add_accessor(times, "SCALAR")
        sampler["output"] = self.add_accessor(values, "VEC4" if path == "rotation" else "VEC3")
        sampler["interpolation"] = "LINEAR"

    def parent_of(self, node: int) -> int | None:
        return next((i for i, n in enumerate(self.gltf.get("nodes", [])) if node in n.get("children", [])), None)

    def local_matrix(self, node: int) -> np.ndarray:
        entry = self.gltf["nodes"][node]
        if "matrix" in entry:
            return np.array(entry["matrix"], dtype=float).reshape(4, 4).T  # column-major
        return trs_matrix(np.array(entry.get("translation", [0.0, 0.0, 0.0]))[None], np.array(entry.get("rotation", [0.0, 0.0, 0.0, 1.0]))[None],
                          np.array(entry.get("scale", [1.0, 1.0, 1.0]))[None])[0]

    def world_matrix(self, node: int | None) -> np.ndarray:
        matrix = np.eye(4)
        while node is not None:
            matrix = self.local_matrix(node) @ matrix
            node = self.parent_of(node)
        return matrix

    def animated(self, animation: int) -> set[int]:
        return {c["target"].get("node") for c in self.gltf["animations"][animation]["channels"]}

    def local_matrices(self, animation: int, node: int, times: np.ndarray) -> np.ndarray:
        """(N, 4, 4) the node's local transform at ``times`` in the animation (rotations read
        linearly between keys, normalised)."""
        entry = self.gltf["nodes"][node]
        if "matrix" in entry:
            return np.repeat(self.local_matrix(node)[None], len(times), axis=0)
        parts = {}
        for path, default in (("translation", [0.0, 0.0, 0.0]), ("rotation", [0.0, 0.0, 0.0, 1.0]), ("scale", [1.0, 1.0, 1.0])):
            channel = next((self.gltf["animations"][animation]["samplers"][c["sampler"]] for c in self.gltf["animations"][animation]["channels"]
                            if c["target"].get("node") == node and c["target"]["path"] == path), None)
            if channel is None:
                parts[path] = np.tile(entry.get(path, default), (len(times), 1)).astype(float)
                continue
            key_times, values = self.keys(channel)
            if channel.get("interpolation") == "STEP":
                parts[path] = values[np.clip(np.searchsorted(key_times, times, side="right") - 1, 0, len(values) - 1)]
            else:
                parts[path] = np.stack([np.interp(times, key_times, values[:, axis]) for axis in range(values.shape[1])], axis=1)
        return trs_matrix(parts["translation"], parts["rotation"] / np.linalg.norm(parts["rotation"], axis=1, keepdims=True), parts["scale"])

    def add_to_skins(self, joint: int, beside: int, inverse_bind: np.ndarray) -> None:
        """``joint`` added to every skin that has ``beside``, with its inverse bind matrix."""
        for skin in self.gltf.get("skins", []):
            if beside not in skin["joints"] or joint in skin["joints"]:
                continue
            skin["joints"].append(joint)
            if "inverseBindMatrices" in skin:
                matrices = self.accessor(skin["inverseBindMatrices"]).reshape(-1, 16)
                skin["inverseBindMatrices"] = self.add_accessor(np.concatenate([matrices, inverse_bind.T.reshape(1, 16)]), "MAT4")


def trs_matrix(translation: np.ndarray, rotation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(N, 4, 4) from (N, 3) translations, (N, 4) quaternions (x, y, z, w: glTF's order) and (N, 3) scales."""
    from scipy.spatial.transform import Rotation

    matrix = np.zeros((len(translation), 4, 4))
    matrix[:, :3, :3] = Rotation.from_quat(rotation).as_matrix() * scale[:, None, :]
    matrix[:, :3, 3] = translation
    matrix[:, 3, 3] = 1.0
    return matrix


def decompose(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(translation, rotation x y z w, scale) of (N, 4, 4) matrices without shear, the
    quaternions' signs kept continuous."""
    from scipy.spatial.transform import Rotation

    scale = np.linalg.norm(matrices[:, :3, :3], axis=1)
    rotation = Rotation.from_matrix(matrices[:, :3, :3] / scale[:, None, :]).as_quat()
    flips = np.concatenate([[1.0], np.sign((rotation[1:] * rotation[:-1]).sum(axis=1) + 1e-12)])
    rotation *= np.cumprod(flips)[:, None]
    return matrices[:, :3, 3].copy(), rotation, scale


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
