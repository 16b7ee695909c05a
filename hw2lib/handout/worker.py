"""The grader's worker: runs a student's functions on inputs the judge sends, returns plain data.

Started by :mod:`hw2lib.handout.remote` as ``python -I worker.py TREE REQ_FD REP_FD [MODULES]``
(inside the sandbox for `hw2 grade --hidden`). TREE is the spliced student tree; its ``hw2lib`` is
the one imported (MODULES, comma-separated, are imported before the first request, and a first
frame ``{"ready": true}`` says so). Each request is a frame of :mod:`hw2lib.handout.protocol`:
``{"id", "target": "module:Qual.name", "args", "kwargs", "track", "outputs"}``. The reply: ``{"id",
"ok": true, "result", "states", "graphs", "files"}``, where ``states`` are the encodable attributes,
after the call, of the arguments the judge named in ``track`` (the judge copies them back),
``graphs`` what was done to each graph argument, and ``files`` the text written to each output path
the judge named in ``outputs``; or ``{"id", "ok": false, "kind": "not_implemented" | "error",
"error": "Type: first line"}``.

Nothing here is trusted: the student's code runs in this process and may rewrite any of it. The
judge checks every reply and decides from the values alone.
"""

import importlib
import os
import sys
import tempfile


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return (text.splitlines()[0] if text else "")[:300]


class RecordingGraph:
    """Stands in for the judge's graph: records advertise / subscribe (callbacks by method name)."""

    __hw2_skip__ = True

    def __init__(self, attrs: dict):
        self.time = attrs.get("time", 0.0)
        self.calls: list = []
        self.topics: dict = {}

    def advertise(self, name, msgtype, node=""):
        self.calls.append(["advertise", str(name), str(msgtype), str(node)])

    def subscribe(self, name, callback, msgtype=None, node=""):
        method = getattr(callback, "__name__", None) if getattr(callback, "__self__", None) is not None else None
        self.calls.append(["subscribe", str(name), method, None if msgtype is None else str(msgtype), str(node)])

    def publish(self, name, msg):
        pass

    def get_param(self, name, default=None):
        return default


class JudgeObject:
    """The worker's stand-in of an object that stays in the judge: its methods are calls back."""

    __hw2_skip__ = True

    def __init__(self, handle: int, methods: list[str], req_fd: int, rep_fd: int):
        self._handle, self._fds = handle, (req_fd, rep_fd)
        for name in methods:
            setattr(self, name, self._method(name))

    def _method(self, name):
        def call(*args, **kwargs):
            from hw2lib.handout import protocol as P

            head, blobs = P.encode([list(args), kwargs])
            P.write_frame(self._fds[1], {"callback": self._handle, "method": name, "args": head[0],
                                         "kwargs": head[1]}, blobs)
            reply, rblobs = P.read_frame(self._fds[0])
            if not reply.get("ok"):
                raise RuntimeError(str(reply.get("error", "the judge refused the call")))
            return P.Decoder(rblobs, trusted_classes=True).value(reply.get("result"))
        call.__name__ = name
        return call


def _resolve(target: str):
    module, _, qual = target.partition(":")
    obj = importlib.import_module(module)
    for part in qual.split("."):
        obj = getattr(obj, part)
    return obj


def serve(tree: str, req_fd: int, rep_fd: int) -> None:
    from hw2lib.handout import protocol as P

    scratch = tempfile.mkdtemp(prefix="hw2-worker-")
    P.write_frame(rep_fd, {"ready": True})
    while True:
        try:
            header, blobs = P.read_frame(req_fd)
        except EOFError:
            return
        rid = header.get("id")
        graphs: list[RecordingGraph] = []

        def graph_factory(attrs, graphs=graphs):
            g = RecordingGraph(attrs)
            graphs.append(g)
            return g

        dec = P.Decoder(blobs, trusted_classes=True, graph_factory=graph_factory,
                        judge_stub=lambda handle, methods: JudgeObject(handle, methods, req_fd, rep_fd))
        files: dict[str, str] = {}
        try:
            args = dec.value(header["args"])
            kwargs = dec.value(header["kwargs"])
            outs = header.get("outputs", {})
            for key, token in outs.items():   # output paths the judge named: written here, sent back
                path = os.path.join(scratch, f"out-{token}")
                if key.isdigit():
                    args[int(key)] = type(args[int(key)])(path)
                else:
                    kwargs[key] = type(kwargs[key])(path)
            func = _resolve(header["target"])
            result = func(*args, **kwargs)
            for token in outs.values():
                path = os.path.join(scratch, f"out-{token}")
                if os.path.isfile(path):
                    with open(path, encoding="utf-8", errors="replace") as f:
                        files[token] = f.read(1 << 20)
            enc = P.Encoder()
            objects = [args[int(k)] if k.isdigit() else kwargs[k] for k in header.get("track", [])]
            reply = {"id": rid, "ok": True, "result": enc.value(result),
                     "states": [enc.module(a, 0) if _is_torch_module(a) else enc.state(a, 0) for a in objects],
                     "graphs": [g.calls for g in graphs], "files": files}
            P.write_frame(rep_fd, reply, enc.blobs)
        except NotImplementedError as err:
            P.write_frame(rep_fd, {"id": rid, "ok": False, "kind": "not_implemented", "error": _first_line(err)})
        except Exception as err:  # noqa: BLE001 - any error in the student's code is a reply
            P.write_frame(rep_fd, {"id": rid, "ok": False, "kind": "error",
                                   "error": f"{type(err).__name__}: {_first_line(err)}".rstrip(": ")})


def _is_torch_module(a) -> bool:
    torch = sys.modules.get("torch")
    return torch is not None and isinstance(a, torch.nn.Module)


def main() -> None:
    tree, req_fd, rep_fd = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    preload = [m for m in (sys.argv[4] if len(sys.argv) > 4 else "").split(",") if m]
    sys.path[:] = [tree] + [p for p in sys.path if p and os.path.abspath(p) != os.path.dirname(__file__)]
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__name__.lower()
                        and "editable" not in getattr(f, "__name__", "").lower()]
    os.chdir(tree)
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):   # the student's prints go nowhere; replies go only to rep_fd
        os.dup2(devnull, fd)
    for name in preload:   # while the judge loads its checks; an import error shows again at the call
        try:
            importlib.import_module(name)
        except BaseException:  # noqa: BLE001, S110
            pass
    serve(tree, req_fd, rep_fd)


if __name__ == "__main__":
    main()
