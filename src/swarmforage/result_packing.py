"""Lossless packing of run results for the ledger: a shared *layout* plus a small binary *payload*.

A run's result is a JSON object (for simulations ``RunResult.to_json()``, about 5–9 KB of
text). Most of it repeats from run to run (key names, the configuration, the structure) or is
numbers that JSON spells out digit by digit. :func:`pack` splits it into

- the **layout**: the object's shape with every leaf replaced by where its value comes from
  (``"=t_90"`` … a ledger column of the same run, ``"=config"`` the run's configuration,
  ``"v"`` the next scalar of the payload, ``"a"`` the next array of the payload, ``"r"`` the
  run's duration minus its siblings, ``"#other:n"`` the counts of ``other``'s values), plus the
  time step ``step`` (s) used for times; many runs share one layout, the ledger stores each
  distinct layout once;
- the **payload**: zlib of a short JSON header (the scalars and each array's encoding) and
  the arrays as little-endian integers of the smallest width that holds them.

Array encodings (each chosen per array, per run):

``iN``  integers (``N`` bytes each);
``sN``  times that are whole multiples of the step: ``k`` with ``float(k) * step == value``
        bit for bit, ``-1`` for ``null`` (the simulator's clock is ``step_count * dt``, so every
        pick time, state time and broadcast time is one);
``f8``  anything else numeric: IEEE-754 doubles, NaN for ``null``.

Integers are stored byte-plane by byte-plane (all low bytes, then the next bytes, …) before
zlib, which compresses slowly varying counts far better. :func:`pack` decodes what it built
and compares the text with the original; a result that does not come back byte for byte is
not packed (the ledger then stores its JSON compressed), so packing never loses anything.
"""

from __future__ import annotations

import json
import math
import zlib
from typing import Any, Mapping

import numpy as np
import numpy.typing as npt

__all__ = ["pack", "unpack", "compress_text", "decompress_text", "CONTEXT_FIELDS"]

#: Result keys that may come from the run's ledger columns instead of the payload.
CONTEXT_FIELDS = ("t_90", "t_end", "censored", "seed", "version", "config")

_INT_TYPES: tuple[type[np.signedinteger], ...] = (np.int8, np.int16, np.int32, np.int64)


def _dumps(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


def compress_text(text: str) -> bytes:
    """zlib (level 9) of UTF-8 text."""
    return zlib.compress(text.encode(), 9)


def decompress_text(blob: bytes) -> str:
    return zlib.decompress(blob).decode()


def _smallest_int(values: np.ndarray) -> np.ndarray:
    lo, hi = (int(values.min()), int(values.max())) if values.size else (0, 0)
    for t in _INT_TYPES:
        info = np.iinfo(t)
        if info.min <= lo and hi <= info.max:
            return values.astype(t)
    raise OverflowError("integer beyond int64")


def _planes(a: np.ndarray) -> bytes:
    """Little-endian bytes of ``a`` grouped by byte position (all byte 0s, then all byte 1s, …)."""
    b = np.ascontiguousarray(a.astype(a.dtype.newbyteorder("<"))).view(np.uint8)
    return b.reshape(-1, a.dtype.itemsize).T.tobytes()


def _from_planes(raw: bytes, dtype: npt.DTypeLike, count: int) -> np.ndarray:
    size = np.dtype(dtype).itemsize
    b = np.frombuffer(raw, dtype=np.uint8).reshape(size, count).T
    return np.ascontiguousarray(b).view(np.dtype(dtype).newbyteorder("<")).ravel()


def _encode_array(values: list, step: float | None) -> tuple[str, bytes] | None:
    """``(code, bytes)`` of a list of numbers / nulls, or ``None`` when no encoding applies."""
    if not values or any(isinstance(v, bool) or not (v is None or isinstance(v, (int, float))) for v in values):
        return None
    if all(isinstance(v, int) for v in values):
        try:
            a = _smallest_int(np.array(values, dtype=np.int64))
        except (OverflowError, ValueError):
            return None
        return f"i{a.dtype.itemsize}", _planes(a)
    if any(isinstance(v, int) for v in values):  # a mixed list: ints and floats print differently
        return None
    x = np.array([math.nan if v is None else v for v in values], dtype=float)
    finite = np.isfinite(x)
    if step is not None and step > 0 and finite.any():
        k = np.rint(np.where(finite, x, 0.0) / step)
        if (np.all(k[finite] >= 0) and np.all(k[finite] < 2**62)
                and np.array_equal(k[finite] * step, x[finite])):
            steps = np.where(finite, k, -1.0).astype(np.int64)
            a = _smallest_int(steps)
            return f"s{a.dtype.itemsize}", _planes(a)
    return "f8", _planes(x.astype("<f8").view("<i8"))


def _decode_array(code: str, raw: bytes, count: int, step: float | None) -> list:
    kind, size = code[0], int(code[1:])
    a = _from_planes(raw, _INT_TYPES[(1, 2, 4, 8).index(size)], count)
    if kind == "f":
        return [None if not math.isfinite(v) else float(v) for v in a.view("<f8")]
    if kind == "i":
        return [int(v) for v in a]
    if step is None:  # whole step counts ("s") are only written when the run's dt is known
        raise ValueError(f"array code {code!r} needs the time step")
    return [None if k < 0 else float(k) * step for k in a.tolist()]


def _steps(values: list, step: float | None) -> np.ndarray | None:
    """Whole step counts of a list of times (s), or ``None`` unless every value is one exactly."""
    if step is None or not values or any(isinstance(v, bool) or not isinstance(v, float) for v in values):
        return None
    x = np.array(values, dtype=float)
    k = np.rint(x / step)
    return k.astype(np.int64) if np.all(k >= 0) and np.array_equal(k * step, x) else None


def _rest_key(node: dict, step: float | None, total: Any) -> str | None:
    """The key whose array is ``t_end`` minus the sum of its siblings, element by element (or ``None``).

    Per-robot times in each state add up to the run's duration; storing one of them as
    the rest of the others costs nothing but the mark ``"r"`` in the layout.
    """
    if len(node) < 2 or not isinstance(total, float) or not all(isinstance(v, list) for v in node.values()):
        return None
    k_total = _steps([total], step)
    maybe = {key: _steps(v, step) for key, v in node.items()}
    counts = {key: c for key, c in maybe.items() if c is not None}
    if k_total is None or len(counts) != len(maybe) or len({c.size for c in counts.values()}) != 1:
        return None
    if not np.all(sum(counts.values()) == k_total[0]):
        return None
    return max(counts, key=lambda key: (int(counts[key].sum()), key))


def _counts_of(node: dict) -> dict[str, str]:
    """``{key: other}`` where the integer list ``node[key]`` counts the values of ``node[other]``.

    ``robot_picks[i]`` (targets robot ``i`` grabbed) is the number of ``picked_by`` entries
    equal to ``i``; storing it costs the mark ``"#picked_by"`` in the layout.
    """
    ints = {k: v for k, v in node.items() if isinstance(v, list) and v
            and all(isinstance(x, int) and not isinstance(x, bool) for x in v)}
    out = {}
    for key, counts in ints.items():
        for other, values in ints.items():
            if other == key or other in out:
                continue
            a = np.asarray(values, dtype=np.int64)
            a = a[a >= 0]
            if a.size and a.max() >= len(counts):
                continue
            if np.bincount(a, minlength=len(counts)).tolist() == counts:
                out[key] = other
                break
    return out


def _split(node: Any, step: float | None, scalars: list, arrays: list, top: bool, context: Mapping[str, Any]):
    if isinstance(node, dict):
        rest = _rest_key(node, step, context.get("t_end"))
        counted = _counts_of(node) if top else {}
        out = {}
        for key, value in node.items():
            if top and key in context and _same(value, context[key]):
                out[key] = "=" + key
            elif key in counted:
                out[key] = f"#{counted[key]}:{len(value)}"
            elif key == rest:
                out[key] = "r"
            else:
                out[key] = _split(value, step, scalars, arrays, False, context)
        return out
    if isinstance(node, list):
        enc = _encode_array(node, step)
        if enc is not None:
            arrays.append((enc[0], len(node), enc[1]))
            return "a"
    scalars.append(node)
    return "v"


def _same(a: Any, b: Any) -> bool:
    return type(a) is type(b) and a == b


def _join(node: Any, scalars: list, arrays: list, context: Mapping[str, Any], step: float | None):
    if isinstance(node, dict):
        out = {k: _join(v, scalars, arrays, context, step) for k, v in node.items()
               if v != "r" and not (isinstance(v, str) and v.startswith("#"))}
        for k, v in node.items():
            if isinstance(v, str) and v.startswith("#"):
                other, length = v[1:].rsplit(":", 1)
                a = np.asarray(out[other], dtype=np.int64)
                out[k] = np.bincount(a[a >= 0], minlength=int(length)).tolist()
            if v == "r":
                if step is None:  # "r" is only written when the run's dt is known
                    raise ValueError(f"layout mark 'r' of {k!r} needs the time step")
                k_total = int(np.rint(context["t_end"] / step))
                used = sum(np.rint(np.array(a, dtype=float) / step).astype(np.int64) for a in out.values())
                out[k] = [float(c) * step for c in np.asarray(k_total - used).tolist()]
        return {k: out[k] for k in node}
    if node == "v":
        return scalars.pop()
    if node == "a":
        return arrays.pop()
    return context[node[1:]]


_KINDS = "isf"
_SIZES = (1, 2, 4, 8)


def _deflate(data: bytes) -> bytes:
    c = zlib.compressobj(9, zlib.DEFLATED, -15)  # raw deflate: no header or checksum (SQLite pages carry none either)
    return c.compress(data) + c.flush()


def _inflate(data: bytes) -> bytes:
    return zlib.decompress(data, -15)


def pack(result_json: str, context: Mapping[str, Any], step: float | None) -> tuple[str, bytes] | None:
    """``(layout_json, payload)`` of a result, or ``None`` when it cannot be packed without loss.

    Parameters
    ----------
    result_json : the run function's output; packed only if it is canonical JSON (sorted
        keys, no spaces) of an object, as every built-in run function writes.
    context : values of :data:`CONTEXT_FIELDS` the ledger keeps anyway (``config`` as the
        parsed configuration); a top-level key equal to one is not repeated in the payload.
    step : s, the time step that times are whole multiples of (``run.dt``), or ``None``.

    Payload (before raw deflate): ``u16`` length of the scalars' JSON, that JSON, one byte
    ``kind·16 + log2(width)`` and a ``u32`` count per array, then the arrays' bytes.
    """
    try:
        data = json.loads(result_json)
    except ValueError:
        return None
    if not isinstance(data, dict) or _dumps(data) != result_json:
        return None
    scalars: list = []
    arrays: list = []
    layout = {"step": step, "shape": _split(data, step, scalars, arrays, True, context)}
    values = _dumps(scalars).encode()
    if len(values) >= 2**16:
        return None
    head = [len(values).to_bytes(2, "little"), values, len(arrays).to_bytes(2, "little")]
    for code, count, _ in arrays:
        head.append(bytes([_KINDS.index(code[0]) * 16 + _SIZES.index(int(code[1:]))]) + count.to_bytes(4, "little"))
    payload = _deflate(b"".join(head) + b"".join(raw for _, _, raw in arrays))
    layout_json = _dumps(layout)
    try:
        if unpack(layout_json, payload, context) != result_json:
            return None
    except (ValueError, KeyError, IndexError, TypeError, ZeroDivisionError):
        return None
    return layout_json, payload


def unpack(layout_json: str, payload: bytes, context: Mapping[str, Any]) -> str:
    """The result JSON text :func:`pack` was given (byte for byte)."""
    layout = json.loads(layout_json)
    step = layout["step"]
    raw = _inflate(payload)
    n = int.from_bytes(raw[:2], "little")
    scalars = json.loads(raw[2:2 + n])
    pos = 2 + n
    k = int.from_bytes(raw[pos:pos + 2], "little")
    pos += 2
    specs = []
    for _ in range(k):
        code = raw[pos]
        specs.append((_KINDS[code // 16], _SIZES[code % 16], int.from_bytes(raw[pos + 1:pos + 5], "little")))
        pos += 5
    arrays = []
    for kind, size, count in specs:
        arrays.append(_decode_array(f"{kind}{size}", raw[pos:pos + size * count], count, step))
        pos += size * count
    scalars.reverse()
    arrays.reverse()
    return _dumps(_join(layout["shape"], scalars, arrays, context, step))
