"""The judge <-> worker wire format: plain data only, never pickle.

A frame is an 8-byte big-endian length, a JSON header, and the raw ``.npy`` bytes of the arrays
the header refers to (``{"__nd__": k}`` is the k-th blob). :func:`encode` turns Python values into
that form; :func:`decode` turns them back. What can cross:

* ``None``, ``bool``, ``int``, ``float`` (NaN and infinities included), ``str``;
* lists, tuples, dicts (any encodable keys), ``pathlib.Path``;
* numpy arrays (numeric and boolean dtypes, read back with ``allow_pickle=False``) and numpy
  scalars, torch tensors (as arrays);
* enum members and named tuples of ``hw2lib`` classes (by module and name);
* objects, as their class's name and their encodable attributes (``__obj__``); torch modules as
  their parameters, buffers, submodules and plain attributes (``__torch__``); a message of
  rosbags' typestore as its fields (``__ns__``, a ``SimpleNamespace`` on the other side); a
  :class:`hw2lib.ros.graph.Graph` as ``__graph__`` (the worker records what is done to it); an
  object whose class lists ``__hw2_judge_side__`` methods as ``__judge__``: it stays in the judge,
  and the worker's stand-in calls those methods back across the pipe (so the judge counts them).

The judge decodes with ``trusted_classes=False``: an enum or named tuple named in a reply must be
defined exactly where it says in the judge's own ``hw2lib``; an object or torch module is rebuilt
only when its class is one of :data:`JUDGE_CLASSES` (without its ``__init__``, public attributes
only), and any other object arrives as a ``SimpleNamespace`` of its data. Nothing a worker sends is
evaluated.
"""

from __future__ import annotations

import enum
import importlib
import io
import json
import math
import os
import struct
import types
from pathlib import Path, PurePath

import numpy as np

MAX_FRAME = 256 << 20        # bytes: a reply's arrays together
MAX_HEADER = 8 << 20         # bytes: a reply's JSON (arrays travel as blobs, not in it)
MAX_ITEMS = 200_000          # values in one header (lists, dicts, numbers...)

# The classes the judge rebuilds from a reply (by name, without running their __init__, public
# attributes only); any other object arrives as a SimpleNamespace of its data.
JUDGE_CLASSES = frozenset({
    "hw2lib.pedestrians.svm:TrainedSVM", "hw2lib.pedestrians.svm:SVMParams", "hw2lib.pedestrians.svm:LinearSVM",
    "hw2lib.transfer.retrain:FinalLayer",
})
MAX_DEPTH = 24
_HEADER = struct.Struct(">Q")


class ProtocolError(Exception):
    """A frame that is not well-formed (or a value that cannot cross)."""


class Unencodable(ProtocolError):
    pass


def _qualname(cls) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _torch():
    import sys

    return sys.modules.get("torch")


class Encoder:
    """Encodes one message; ``blobs`` collects the arrays' ``.npy`` bytes."""

    def __init__(self, handles: list | None = None):
        self.blobs: list[bytes] = []
        self.handles = handles   # the judge's: objects that stay in the judge (``__hw2_judge_side__``)

    def array(self, a: np.ndarray) -> dict:
        if a.dtype.hasobject or a.dtype.kind not in "biufc":
            raise Unencodable(f"an array of dtype {a.dtype} cannot cross (numbers and booleans only)")
        buf = io.BytesIO()
        np.save(buf, np.asarray(a, order="C"), allow_pickle=False)
        self.blobs.append(buf.getvalue())
        return {"__nd__": len(self.blobs) - 1}

    def value(self, v, depth: int = 0):
        if depth > MAX_DEPTH:
            raise Unencodable("nested too deeply")
        if v is None or isinstance(v, bool | str):
            return v
        if getattr(type(v), "__hw2_skip__", False):
            raise Unencodable("stays in its process")
        if isinstance(v, int) and not isinstance(v, enum.Enum):
            return int(v)
        if isinstance(v, float) and not isinstance(v, enum.Enum):
            return float(v) if math.isfinite(v) else {"__float__": repr(float(v))}
        if isinstance(v, np.ndarray):
            return self.array(v)
        if isinstance(v, np.generic):
            if v.dtype.kind not in "biufc":
                raise Unencodable(f"a numpy scalar of dtype {v.dtype} cannot cross")
            return {"__np__": self.array(np.asarray(v))["__nd__"]}
        torch = _torch()
        if torch is not None and isinstance(v, torch.Tensor):
            return {"__tensor__": self.array(v.detach().cpu().numpy())["__nd__"]}
        if isinstance(v, enum.Enum):
            return {"__enum__": _qualname(type(v)), "name": v.name}
        if isinstance(v, tuple) and hasattr(type(v), "_fields"):
            return {"__nt__": _qualname(type(v)), "fields": [self.value(x, depth + 1) for x in v]}
        if isinstance(v, tuple):
            return {"__tuple__": [self.value(x, depth + 1) for x in v]}
        if isinstance(v, list):
            return [self.value(x, depth + 1) for x in v]
        if isinstance(v, dict):
            return {"__dict__": [[self.value(k, depth + 1), self.value(x, depth + 1)] for k, x in v.items()]}
        if isinstance(v, PurePath):
            return {"__path__": str(v)}
        if isinstance(v, types.SimpleNamespace):
            return {"__ns__": self.state(v, depth)}
        if torch is not None and isinstance(v, torch.nn.Module):
            return self.module(v, depth)
        if is_graph(v):
            return {"__graph__": {"time": self.value(getattr(v, "time", 0.0), depth + 1)}}
        methods = getattr(type(v), "__hw2_judge_side__", None)
        if methods and self.handles is not None:   # it stays in the judge; the worker calls back
            self.handles.append(v)
            return {"__judge__": len(self.handles) - 1, "methods": [str(m) for m in methods]}
        if callable(v) and not hasattr(v, "__dict__"):
            raise Unencodable(f"{type(v).__name__} cannot cross")
        if isinstance(v, types.FunctionType | types.MethodType | types.ModuleType | type):
            raise Unencodable(f"a {type(v).__name__} cannot cross")
        if hasattr(v, "__dict__") or hasattr(type(v), "__slots__") or hasattr(type(v), "__dataclass_fields__"):
            name = _qualname(type(v))
            if ".<locals>." in name or type(v).__module__.startswith("rosbags"):
                return {"__ns__": self.state(v, depth)}
            return {"__obj__": name, "state": self.state(v, depth)}
        raise Unencodable(f"a {type(v).__name__} cannot cross")

    def state(self, obj, depth: int) -> dict:
        """The encodable attributes of ``obj`` (others are left behind)."""
        names = list(getattr(obj, "__dict__", {}))
        for cls in type(obj).__mro__:
            names += [n for n in getattr(cls, "__slots__", ()) if isinstance(n, str)]
        names += list(getattr(type(obj), "__dataclass_fields__", {}))
        out = {}
        for name in dict.fromkeys(names):
            if name.startswith("__"):
                continue
            try:
                out[name] = self.value(getattr(obj, name), depth + 1)
            except (Unencodable, AttributeError):
                continue
        return out

    def module(self, m, depth: int) -> dict:
        plain = {k: v for k, v in vars(m).items() if not k.startswith("_") and k != "training"}
        attrs = {}
        for k, v in plain.items():
            try:
                attrs[k] = self.value(v, depth + 1)
            except Unencodable:
                continue
        return {"__torch__": _qualname(type(m)),
                "params": {k: self.array(p.detach().cpu().numpy())["__nd__"] for k, p in m._parameters.items()
                           if p is not None},
                "buffers": {k: self.array(b.detach().cpu().numpy())["__nd__"] for k, b in m._buffers.items()
                            if b is not None},
                "children": {k: self.module(c, depth + 1) for k, c in m._modules.items() if c is not None},
                "attrs": attrs}


def is_graph(v) -> bool:
    cls = type(v)
    return cls.__name__ == "Graph" and cls.__module__ == "hw2lib.ros.graph"


class Decoder:
    """Decodes one message. ``trusted_classes`` (the worker) imports any named class; the judge's
    decoder resolves only ``hw2lib`` classes and never runs their ``__init__``."""

    def __init__(self, blobs: list[bytes], *, trusted_classes: bool, graph_factory=None, judge_stub=None):
        self.blobs, self.trusted, self.graph_factory = blobs, trusted_classes, graph_factory
        self.judge_stub = judge_stub   # the worker's: makes the stand-in of a judge-side object

    def array(self, ref) -> np.ndarray:
        if not isinstance(ref, int) or not 0 <= ref < len(self.blobs):
            raise ProtocolError("an array reference out of range")
        try:
            a = np.load(io.BytesIO(self.blobs[ref]), allow_pickle=False)
        except (ValueError, OSError, EOFError) as err:
            raise ProtocolError(f"an array does not read: {err}") from None
        if a.dtype.kind not in "biufc":
            raise ProtocolError(f"an array of dtype {a.dtype}")
        return a

    def cls(self, name, *, kinds=()):
        """The class ``module:qualname``. The judge's decoder takes only a class defined exactly
        there (no walking through other modules' attributes) and, for objects and torch modules,
        only one of :data:`JUDGE_CLASSES`; ``kinds`` are the base classes it must have."""
        if not isinstance(name, str) or ":" not in name:
            raise ProtocolError("a class name is not module:qualname")
        module, qual = name.split(":", 1)
        if not self.trusted and not (module == "hw2lib" or module.startswith("hw2lib.")):
            raise ProtocolError(f"class {name!r} is not one of the workbook's")
        try:
            obj = importlib.import_module(module)
            for part in qual.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError, ValueError) as err:
            raise ProtocolError(f"class {name!r} not found: {err}") from None
        if not isinstance(obj, type):
            raise ProtocolError(f"{name!r} is not a class")
        if not self.trusted:
            if obj.__module__ != module or obj.__qualname__ != qual:
                raise ProtocolError(f"{name!r} is not defined there")
            if kinds and not issubclass(obj, kinds):
                raise ProtocolError(f"{name!r} is not of the kind expected here")
        return obj

    def value(self, v, depth: int = 0):
        if depth > MAX_DEPTH:
            raise ProtocolError("nested too deeply")
        if v is None or isinstance(v, bool | int | float | str):
            return v
        if isinstance(v, list):
            return [self.value(x, depth + 1) for x in v]
        if isinstance(v, dict) and "__torch__" in v:
            return self.module(v, depth)
        if not isinstance(v, dict) or len(v) not in (1, 2):
            raise ProtocolError("an unknown value form")
        (tag, body), *rest = v.items()
        if tag == "__float__" and body in ("nan", "inf", "-inf"):
            return float(body)
        if tag == "__nd__":
            return self.array(body)
        if tag == "__np__":
            a = self.array(body)
            if a.shape != ():
                raise ProtocolError("a numpy scalar that is not 0-d")
            return a[()]
        if tag == "__tensor__":
            import torch

            return torch.from_numpy(self.array(body).copy())
        if tag == "__tuple__" and isinstance(body, list):
            return tuple(self.value(x, depth + 1) for x in body)
        if tag == "__dict__" and isinstance(body, list):
            return self.mapping(body, depth)
        if tag == "__path__" and isinstance(body, str):
            return Path(body)
        return self.named(tag, body, rest[0][1] if rest else None, depth)

    def mapping(self, body: list, depth: int) -> dict:
        out = {}
        for pair in body:
            if not (isinstance(pair, list) and len(pair) == 2):
                raise ProtocolError("a dict entry is not a pair")
            key = self.value(pair[0], depth + 1)
            try:
                out[key] = self.value(pair[1], depth + 1)
            except TypeError:
                raise ProtocolError("an unhashable dict key") from None
        return out

    def named(self, tag: str, body, second, depth: int):
        """The tagged values that name a class or a stand-in (``second`` is the tag's second field)."""
        rest = [(None, second)] if second is not None else []
        if tag == "__enum__" and rest:
            cls = self.cls(body, kinds=(enum.Enum,))
            if not issubclass(cls, enum.Enum) or rest[0][1] not in cls.__members__:
                raise ProtocolError(f"{body} has no member {rest[0][1]!r}")
            return cls[rest[0][1]]
        if tag == "__nt__" and rest:
            cls = self.cls(body, kinds=(tuple,))
            if not (issubclass(cls, tuple) and hasattr(cls, "_fields")):
                raise ProtocolError(f"{body} is not a named tuple")
            fields = self.value(rest[0][1], depth + 1)
            if not isinstance(fields, list) or len(fields) != len(cls._fields):
                raise ProtocolError(f"{body} takes {len(cls._fields)} fields")
            return tuple.__new__(cls, fields)
        if tag == "__ns__":
            return types.SimpleNamespace(**self.attrs(body, depth))
        if tag == "__judge__" and rest:
            if self.judge_stub is None:
                raise ProtocolError("a judge-side object cannot cross this way")
            return self.judge_stub(body, [str(m) for m in rest[0][1]])
        if tag == "__graph__":
            if self.graph_factory is None:
                raise ProtocolError("a graph cannot cross this way")
            return self.graph_factory(self.attrs(body, depth))
        if tag == "__obj__" and rest:
            if not self.trusted and body not in JUDGE_CLASSES:   # anything else is data, never a class
                return types.SimpleNamespace(**self.attrs(rest[0][1], depth))
            cls = self.cls(body)
            obj = object.__new__(cls)
            self.restore(obj, rest[0][1], depth)
            return obj
        raise ProtocolError(f"an unknown tag {tag!r}")

    def attrs(self, body, depth) -> dict:
        if not isinstance(body, dict):
            raise ProtocolError("attributes are not a mapping")
        return {str(k): self.value(x, depth + 1) for k, x in body.items()}

    def restore(self, obj, state, depth: int = 0) -> None:
        """Set the decoded attributes of ``state`` on ``obj`` (the judge's decoder: public ones only)."""
        for k, x in self.attrs(state, depth).items():
            if k.startswith("__") or (not self.trusted and k.startswith("_")):
                continue
            try:
                object.__setattr__(obj, k, x)
            except (AttributeError, TypeError):
                continue

    def module(self, v: dict, depth: int = 0):
        import torch

        name = v.get("__torch__")
        if not self.trusted and name not in JUDGE_CLASSES:
            raise ProtocolError(f"torch module {name!r} is not one the judge rebuilds")
        cls = self.cls(name, kinds=(torch.nn.Module,))
        if not issubclass(cls, torch.nn.Module):
            raise ProtocolError(f"{name!r} is not a torch module")
        m = cls.__new__(cls)
        torch.nn.Module.__init__(m)
        self.update_module(m, v, depth)
        return m

    def update_module(self, m, v: dict, depth: int = 0) -> None:
        """Copy the parameters, buffers, submodules and attributes of ``v`` into module ``m``."""
        import torch

        if not isinstance(v, dict) or "params" not in v:
            raise ProtocolError("a torch module without parameters")
        for name, ref in dict(v.get("params", {})).items():
            t = torch.from_numpy(self.array(ref).copy())
            p = m._parameters.get(name)
            if p is not None and p.shape == t.shape:
                with torch.no_grad():
                    p.copy_(t)
            else:
                m._parameters[name] = torch.nn.Parameter(t)
        for name, ref in dict(v.get("buffers", {})).items():
            m._buffers[name] = torch.from_numpy(self.array(ref).copy())
        for name, child in dict(v.get("children", {})).items():
            if name in m._modules and m._modules[name] is not None:
                self.update_module(m._modules[name], child, depth + 1)
            else:
                m._modules[name] = self.module(child, depth + 1)
        self.restore(m, v.get("attrs", {}), depth)


def encode(value) -> tuple[object, list[bytes]]:
    enc = Encoder()
    return enc.value(value), enc.blobs


def write_frame(fd: int, header: dict, blobs: list[bytes] = (), write=os.write) -> None:
    """Write one frame to file descriptor ``fd`` (``write`` as ``os.write``, e.g. with a deadline)."""
    head = json.dumps({**header, "blobs": [len(b) for b in blobs]}).encode()
    body = _HEADER.pack(len(head)) + head
    for chunk in (body, *blobs):
        view = memoryview(chunk)
        while view:
            n = write(fd, view)
            view = view[n:]


def _read_exact(fd: int, n: int, read=os.read) -> bytes:
    parts, got = [], 0
    while got < n:
        chunk = read(fd, min(n - got, 1 << 20))
        if not chunk:
            raise EOFError("the other side closed the pipe")
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def read_frame(fd: int, read=os.read) -> tuple[dict, list[bytes]]:
    """Read one frame from ``fd``: (header, blobs); :class:`ProtocolError` if it is not well-formed."""
    (size,) = _HEADER.unpack(_read_exact(fd, _HEADER.size, read))
    if size > MAX_HEADER:
        raise ProtocolError(f"a frame header of {size} bytes (at most {MAX_HEADER})")
    raw = _read_exact(fd, size, read)
    if raw.count(b",") + raw.count(b"[") + raw.count(b"{") > MAX_ITEMS:
        raise ProtocolError(f"a frame header of more than {MAX_ITEMS} values")
    try:
        header = json.loads(raw)
    except (ValueError, UnicodeDecodeError, RecursionError):
        raise ProtocolError("a frame header that is not JSON") from None
    sizes = header.get("blobs") if isinstance(header, dict) else None
    if not (isinstance(sizes, list) and all(isinstance(s, int) and 0 <= s for s in sizes)
            and sum(sizes) <= MAX_FRAME):
        raise ProtocolError("a frame without a valid blob list")
    return header, [_read_exact(fd, s, read) for s in sizes]
