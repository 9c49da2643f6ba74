"""Checks the ctypes mirrors of wire.py against the Rust layouts.

    .venv/bin/python examples/python/check_layout.py [LAYOUT_JSON]

LAYOUT_JSON defaults to target/wire-layout.json, which the Rust layout test writes
(``cargo test --release -p bus wire``). For every mirrored type: the iceoryx2 type name, size,
alignment, and each field's name, order, type, offset and size; and every constant that wire.py
also defines. Exits 0 when all match, 1 on a mismatch (each one printed), 2 when the file is
missing or unreadable.
"""

import ctypes
import json
import pathlib
import sys

import wire

_SCALARS = {
    ctypes.c_uint8: "u8",
    ctypes.c_uint16: "u16",
    ctypes.c_uint32: "u32",
    ctypes.c_uint64: "u64",
    ctypes.c_int8: "i8",
    ctypes.c_int16: "i16",
    ctypes.c_int32: "i32",
    ctypes.c_int64: "i64",
    ctypes.c_float: "f32",
    ctypes.c_double: "f64",
}


def rust_type(t) -> str:
    """The layout file's spelling of a ctypes type: ``u64``, ``u8[5]``, ``DriveStatus[3]``."""
    if isinstance(t, type) and issubclass(t, ctypes.Array):
        return f"{rust_type(t._type_)}[{t._length_}]"
    if isinstance(t, type) and issubclass(t, ctypes.Structure):
        return t.__name__
    for c, name in _SCALARS.items():
        if t is c:
            return name
    return t.__name__


def check(layout: dict) -> list:
    """Every mismatch between wire.py and ``layout``, as text."""
    errors = []
    if layout.get("wire_version") != wire.WIRE_VERSION:
        errors.append(f"wire_version: Rust {layout.get('wire_version')}, wire.py {wire.WIRE_VERSION}")
    by_name = {t["name"]: t for t in layout["types"]}
    for cls in wire.TYPES:
        name = cls.__name__
        rust = by_name.get(name)
        if rust is None:
            errors.append(f"{name}: not in the layout file")
            continue
        if cls.type_name() != rust["type_name"]:
            errors.append(f"{name}: type name {cls.type_name()!r}, Rust {rust['type_name']!r}")
        if ctypes.sizeof(cls) != rust["size"]:
            errors.append(f"{name}: size {ctypes.sizeof(cls)}, Rust {rust['size']}")
        if ctypes.alignment(cls) != rust["align"]:
            errors.append(f"{name}: alignment {ctypes.alignment(cls)}, Rust {rust['align']}")
        ours = [f[0] for f in cls._fields_]
        theirs = [f["name"] for f in rust["fields"]]
        if ours != theirs:
            errors.append(f"{name}: fields {ours}, Rust {theirs}")
        types = dict((f[0], f[1]) for f in cls._fields_)
        for f in rust["fields"]:
            if f["name"] not in types:
                continue
            d = getattr(cls, f["name"])
            ty = rust_type(types[f["name"]])
            if (d.offset, d.size, ty) != (f["offset"], f["size"], f["type"]):
                errors.append(
                    f"{name}.{f['name']}: {ty} at {d.offset} ({d.size} bytes), "
                    f"Rust {f['type']} at {f['offset']} ({f['size']} bytes)"
                )
    for key, value in layout.get("constants", {}).items():
        if hasattr(wire, key) and getattr(wire, key) != value:
            errors.append(f"constant {key}: wire.py {getattr(wire, key)}, Rust {value}")
    return errors


def main(argv) -> int:
    root = pathlib.Path(__file__).resolve().parents[2]
    path = pathlib.Path(argv[1]) if len(argv) > 1 else root / "target" / "wire-layout.json"
    try:
        layout = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        print(f"check_layout: cannot read {path}: {e} (the Rust layout test writes it: "
              "cargo test --release -p bus wire)", file=sys.stderr)
        return 2
    errors = check(layout)
    for e in errors:
        print(f"mismatch: {e}", file=sys.stderr)
    checked = sum(1 for k in layout.get("constants", {}) if hasattr(wire, k))
    if errors:
        print(f"check_layout: {len(errors)} mismatch(es) against {path}", file=sys.stderr)
        return 1
    print(f"check_layout: {len(wire.TYPES)} types and {checked} constants match {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
