"""Binary FBX as a tree of nodes, read and written back byte for byte, so that a write can
change one bone's translation curves and leave everything else (rest pose, other bones'
keys, other takes, names, meshes) exactly as the file had it.

Blender's FBX exporter cannot do that: it bakes every bone on every frame and writes the
pose of the current frame as an armature-only file's rest pose. Each node keeps its
properties' bytes as read (compressed arrays stay compressed); only properties set anew
are encoded. Layout (Autodesk's, as Blender's ``io_scene_fbx`` reads it): a 27-byte
header, nodes (end offset, property count, property bytes, name, properties, children,
a null record after children), a footer whose zero padding aligns it to 16 bytes.
"""

from __future__ import annotations

import dataclasses
import struct
import zlib

import numpy as np

from ..errors import InputError

MAGIC = b"Kaydara FBX Binary  \x00\x1a\x00"
KTIME_PER_SECOND = 46186158000  # FBX 7's time unit
_ARRAYS = {b"f": "<f4", b"d": "<f8", b"l": "<i8", b"i": "<i4", b"b": "<u1"}
_SCALARS = {b"Y": "<h", b"C": "<?", b"I": "<i", b"F": "<f", b"D": "<d", b"L": "<q"}


@dataclasses.dataclass
class Node:
    name: bytes
    props: list  # (type code, raw bytes after the code)
    children: list["Node"]
    closed: bool  # whether a null record ends its children

    def value(self, index: int):
        kind, raw = self.props[index]
        if kind in _SCALARS:
            return struct.unpack(_SCALARS[kind], raw)[0]
        if kind in (b"S", b"R"):
            return raw[4:]
        length, encoding, _ = struct.unpack("<III", raw[:12])
        data = zlib.decompress(raw[12:]) if encoding else raw[12:]
        return np.frombuffer(data, dtype=_ARRAYS[kind], count=length)

    def set_array(self, index: int, values: np.ndarray) -> None:
        kind = self.props[index][0]
        data = np.ascontiguousarray(values, dtype=_ARRAYS[kind]).tobytes()
        packed = zlib.compress(data) if len(data) > 128 else data  # as Autodesk's writer does for larger arrays
        self.props[index] = (kind, struct.pack("<III", len(values), int(packed is not data), len(packed)) + packed)

    def child(self, name: bytes) -> "Node | None":
        return next((c for c in self.children if c.name == name), None)

    @staticmethod
    def make(name: bytes, values: list, children: list | None = None) -> "Node":
        """A new node from (type code, value) pairs: scalars, strings (bytes) or arrays."""
        node = Node(name, [], children or [], bool(children))
        for kind, value in values:
            if kind in _SCALARS:
                node.props.append((kind, struct.pack(_SCALARS[kind], value)))
            elif kind in (b"S", b"R"):
                node.props.append((kind, struct.pack("<I", len(value)) + value))
            else:
                node.props.append((kind, b""))
                node.set_array(len(node.props) - 1, np.asarray(value))
        return node


@dataclasses.dataclass
class Document:
    version: int
    nodes: list[Node]
    footer: bytes
    tail_alignment: int | None = None  # where the footer's fixed part began, modulo 16

    def top(self, name: bytes) -> Node | None:
        return next((n for n in self.nodes if n.name == name), None)


def _property(data: bytes, at: int) -> tuple[bytes, bytes, int]:
    kind = data[at:at + 1]
    at += 1
    if kind in _SCALARS:
        size = struct.calcsize(_SCALARS[kind])
    elif kind in (b"S", b"R"):
        size = 4 + struct.unpack_from("<I", data, at)[0]
    elif kind in _ARRAYS:
        size = 12 + struct.unpack_from("<I", data, at + 8)[0]
    else:
        raise ValueError(f"unknown property type {kind!r}")
    return kind, data[at:at + size], at + size


def parse(data: bytes, path: str = "") -> Document:
    if not data.startswith(MAGIC):
        raise InputError("not a binary FBX file (ASCII FBX is read, but written only as binary FBX by Blender)", path)
    version = struct.unpack_from("<I", data, 23)[0]
    wide = version >= 7500
    head, null = ("<QQQB", 25) if wide else ("<IIIB", 13)

    def node(at: int) -> tuple[Node | None, int]:
        end, count, _, name_length = struct.unpack_from(head, data, at)
        if end == 0:
            return None, at + null
        at += null
        name = data[at:at + name_length]
        at += name_length
        props = []
        for _ in range(count):
            kind, raw, at = _property(data, at)
            props.append((kind, raw))
        children, closed = [], False
        while at < end:
            child, at = node(at)
            if child is None:
                closed = True
                break
            children.append(child)
        if at != end:
            raise ValueError(f"node {name!r} ends at {at}, not {end}")
        return Node(name, props, children, closed), end

    try:
        at, nodes = 27, []
        while True:
            top, at = node(at)
            if top is None:
                break
            nodes.append(top)
    except (struct.error, ValueError, zlib.error) as error:
        raise InputError(f"a broken binary FBX file ({error})", path) from None
    return Document(version, nodes, data[at:], (len(data) - 140) % 16)


def write(document: Document) -> bytes:
    wide = document.version >= 7500
    head, null = ("<QQQB", 25) if wide else ("<IIIB", 13)
    out = bytearray(MAGIC + struct.pack("<I", document.version))

    def emit(node: Node) -> None:
        start = len(out)
        out.extend(b"\0" * null)
        out.extend(node.name)
        props = b"".join(kind + raw for kind, raw in node.props)
        out.extend(props)
        for child in node.children:
            emit(child)
        if node.closed or node.children:
            out.extend(b"\0" * null)
        out[start:start + null] = struct.pack(head, len(out), len(node.props), len(props), len(node.name))

    for node in document.nodes:
        emit(node)
    out.extend(b"\0" * null)
    footer = document.footer
    # the footer's 16-byte id, 4 zero bytes, zero padding, then 140 fixed bytes: the padding
    # keeps the fixed part at the same offset modulo 16 as the file read had it
    if len(footer) >= 20 + 140 and not footer[20:-140].strip(b"\0") and document.tail_alignment is not None:
        pad = len(footer) - 160
        pad += (document.tail_alignment - (len(out) + 20 + pad)) % 16
        footer = footer[:20] + b"\0" * (pad - 16 if pad > 16 else pad) + footer[-140:]
    out.extend(footer)
    return bytes(out)


def object_name(node: Node) -> bytes:
    """An object's name without its class (``b"mixamorig:Hips\\x00\\x01Model"`` -> ``b"mixamorig:Hips"``)."""
    return node.value(1).split(b"\x00\x01")[0]


class Scene:
    """The objects and connections of a document, for finding a bone's translation curves per take."""

    def __init__(self, document: Document):
        self.document = document
        objects = document.top(b"Objects")
        connections = document.top(b"Connections")
        if objects is None or connections is None:
            raise InputError("a binary FBX file without Objects or Connections")
        self.objects_node = objects
        self.connections_node = connections
        self.objects = {o.value(0): o for o in objects.children if o.props and o.props[0][0] == b"L"}
        self.links = [(c.value(0), c.value(1), c.value(2), c.value(3) if len(c.props) > 3 else None) for c in connections.children]

    def parents(self, child: int) -> list[tuple[int, bytes | None]]:
        return [(parent, prop) for _, c, parent, prop in self.links if c == child]

    def children(self, parent: int) -> list[tuple[int, bytes | None]]:
        return [(child, prop) for _, child, p, prop in self.links if p == parent]

    def model(self, name: str) -> int | None:
        wanted = name.encode()
        return next((i for i, o in self.objects.items() if o.name == b"Model" and object_name(o) == wanted), None)

    def stacks(self) -> dict[str, int]:
        return {object_name(o).decode(errors="replace"): i for i, o in self.objects.items() if o.name == b"AnimationStack"}

    def layers(self, stack: int) -> list[int]:
        return [c for c, _ in self.children(stack) if self.objects.get(c) is not None and self.objects[c].name == b"AnimationLayer"]

    def translation_node(self, model: int, layer: int, prop: bytes = b"Lcl Translation") -> int | None:
        """The curve node that animates the model's ``prop`` (Lcl Translation) in ``layer``."""
        for child, linked in self.children(model):
            node = self.objects.get(child)
            if node is not None and node.name == b"AnimationCurveNode" and linked == prop and (layer, None) in self.parents(child):
                return child
        return None

    def property(self, model: int, name: bytes, default):
        """A model's Properties70 value (a number or a 3-vector)."""
        properties = self.objects[model].child(b"Properties70")
        for p in properties.children if properties else []:
            if p.value(0) == name:
                values = [p.value(i) for i in range(4, len(p.props))]
                return np.array(values, dtype=float) if len(values) > 1 else values[0]
        return default

    def curves(self, curve_node: int) -> dict[int, int]:
        """axis (0, 1, 2) -> AnimationCurve id."""
        return {b"XYZ".index(prop[-1:]): c for c, prop in self.children(curve_node)
                if prop in (b"d|X", b"d|Y", b"d|Z") and self.objects[c].name == b"AnimationCurve"}

    def default_translation(self, model: int, name: bytes = b"Lcl Translation") -> np.ndarray:
        return np.asarray(self.property(model, name, np.zeros(3)), dtype=float)

    def new_id(self) -> int:
        return max([*self.objects, 0]) + 1 + len(self.links)

    def connect(self, kind: bytes, child: int, parent: int, prop: bytes | None = None) -> None:
        values = [(b"S", kind), (b"L", child), (b"L", parent)] + ([(b"S", prop)] if prop is not None else [])
        self.connections_node.children.append(Node.make(b"C", values))
        self.links.append((kind, child, parent, prop))

    def add_object(self, node: Node) -> int:
        self.objects_node.children.append(node)
        self.objects[node.value(0)] = node
        return node.value(0)


def curve_keys(curve: Node) -> tuple[np.ndarray, np.ndarray]:
    """(times in KTime, values) of an AnimationCurve."""
    return curve.child(b"KeyTime").value(0).astype(np.int64), curve.child(b"KeyValueFloat").value(0).astype(float)


def evaluate_curve(curve: Node, times: np.ndarray) -> np.ndarray:
    """The curve's value at ``times`` (KTime): constant keys held, cubic ones read as linear
    between their keys (exact at the keys themselves, where the new keys are put)."""
    key_times, values = curve_keys(curve)
    if len(key_times) == 0:
        return np.full(len(times), float(curve.child(b"Default").value(0)) if curve.child(b"Default") else 0.0)
    flags = curve.child(b"KeyAttrFlags").value(0)
    counts = curve.child(b"KeyAttrRefCount").value(0)
    per_key = np.repeat(flags, counts)[: len(key_times)]
    linear = np.interp(times.astype(float), key_times.astype(float), values)
    held = values[np.clip(np.searchsorted(key_times, times, side="right") - 1, 0, len(values) - 1)]
    constant = (per_key & 0x2) != 0  # eInterpolationConstant
    which = np.clip(np.searchsorted(key_times, times, side="right") - 1, 0, len(values) - 1)
    return np.where(constant[which], held, linear)


def set_curve_keys(curve: Node, times: np.ndarray, values: np.ndarray) -> None:
    """Replace an AnimationCurve's keys; keys at unchanged times keep their attributes, new
    ones are linear (the importers' and engines' common ground)."""
    old_times, _ = curve_keys(curve)
    curve.child(b"KeyTime").set_array(0, times.astype(np.int64))
    curve.child(b"KeyValueFloat").set_array(0, values.astype(np.float32))
    if len(old_times) == len(times) and np.array_equal(old_times, times):
        return
    curve.child(b"KeyAttrFlags").set_array(0, np.array([0x4 | 0x100], dtype=np.int32))  # linear, auto tangent
    curve.child(b"KeyAttrDataFloat").set_array(0, np.zeros(4, dtype=np.float32))
    curve.child(b"KeyAttrRefCount").set_array(0, np.array([len(times)], dtype=np.int32))


def new_curve(scene: Scene, times: np.ndarray, values: np.ndarray) -> int:
    identifier = scene.new_id()
    curve = Node.make(b"AnimationCurve", [(b"L", identifier), (b"S", b"\x00\x01AnimCurve"), (b"S", b"")], [
        Node.make(b"Default", [(b"D", float(values[0]) if len(values) else 0.0)]),
        Node.make(b"KeyVer", [(b"I", 4008)]),
        Node.make(b"KeyTime", [(b"l", times.astype(np.int64))]),
        Node.make(b"KeyValueFloat", [(b"f", values.astype(np.float32))]),
        Node.make(b"KeyAttrFlags", [(b"i", np.array([0x4 | 0x100], dtype=np.int32))]),
        Node.make(b"KeyAttrDataFloat", [(b"f", np.zeros(4, dtype=np.float32))]),
        Node.make(b"KeyAttrRefCount", [(b"i", np.array([len(times)], dtype=np.int32))]),
    ])
    return scene.add_object(curve)


def new_translation_node(scene: Scene, model: int, layer: int, default: np.ndarray, kind: bytes = b"T",
                         prop: bytes = b"Lcl Translation") -> int:
    identifier = scene.new_id()
    properties = Node.make(b"Properties70", [], [
        Node.make(b"P", [(b"S", f"d|{axis}".encode()), (b"S", b"Number"), (b"S", b""), (b"S", b"A"), (b"D", float(value))])
        for axis, value in zip("XYZ", default)])
    properties.closed = True
    node = Node.make(b"AnimationCurveNode", [(b"L", identifier), (b"S", kind + b"\x00\x01AnimCurveNode"), (b"S", b"")], [properties])
    scene.add_object(node)
    scene.connect(b"OO", identifier, layer)
    scene.connect(b"OP", identifier, model, prop)
    return identifier


def set_curves(scene: Scene, model: int, layer: int, prop: bytes, kind: bytes, times: np.ndarray, values: np.ndarray) -> None:
    """The model's ``prop`` (Lcl Translation, Lcl Rotation) keyed anew in ``layer``: (N, 3) ``values`` at ``times``."""
    node = scene.translation_node(model, layer, prop)
    if node is None:
        node = new_translation_node(scene, model, layer, values[0], kind, prop)
    found = scene.curves(node)
    for axis in range(3):
        if axis in found:
            set_curve_keys(scene.objects[found[axis]], times, values[:, axis])
        else:
            curve = new_curve(scene, times, values[:, axis])
            scene.connect(b"OP", curve, node, f"d|{'XYZ'[axis]}".encode())


def p70(name: bytes, kind: bytes, values) -> Node:
    return Node.make(b"P", [(b"S", name), (b"S", kind), (b"S", b""), (b"S", b"A"), *((b"D", float(v)) for v in values)])


def frame_rate(document: Document) -> float | None:
    """The file's frame rate from GlobalSettings (TimeMode, or CustomFrameRate)."""
    rates = {1: 120, 2: 100, 3: 60, 4: 50, 5: 48, 6: 30, 7: 30, 8: 30, 9: 29.97, 10: 25, 11: 24, 12: 1000, 13: 23.976, 15: 96, 16: 72, 17: 59.94}
    settings = document.top(b"GlobalSettings")
    properties = settings.child(b"Properties70") if settings else None
    mode, custom = None, None
    for p in properties.children if properties else []:
        if p.value(0) == b"TimeMode":
            mode = p.value(4)
        elif p.value(0) == b"CustomFrameRate":
            custom = p.value(4)
    if mode == 14 and custom and custom > 0:
        return float(custom)
    return float(rates[mode]) if mode in rates else None
