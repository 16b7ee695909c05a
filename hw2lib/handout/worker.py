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

``python -I worker.py --zygote SOCKET_FD [MODULES]`` is a pre-warmed parent of workers (a class
graded by judge servers): it imports MODULES (third-party libraries only, never ``hw2lib``), then
serves JSON requests on the Unix socket SOCKET_FD, each answered with its ``id``: ``start`` (with
the request and reply pipes as ancillary descriptors and ``tree``, ``preload``: a child forked as a
worker over ``tree``, which closes the socket before any student code runs), ``status`` (a child's
exit status, once it has one), ``count`` (the processes besides the zygote, the sandbox's init and
the given child), ``reset`` (every other process of the sandbox killed and reaped, ``/tmp`` and
``/dev/shm`` emptied, System V IPC objects removed, their CPU seconds returned) and ``ping``. The
zygote is not dumpable (no process of its uid can trace it or read its memory) and ignores every
signal it can; the judge resets it after each submission and replaces it when it does not answer.
It only ever runs in its sandbox (its own PID and IPC namespaces: what it kills and removes is the
sandbox's).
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
    if sys.argv[1] == "--zygote":
        zygote(int(sys.argv[2]), [m for m in (sys.argv[3] if len(sys.argv) > 3 else "").split(",") if m])
        return
    run_worker(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]),
               [m for m in (sys.argv[4] if len(sys.argv) > 4 else "").split(",") if m])


def run_worker(tree: str, req_fd: int, rep_fd: int, preload: list[str]) -> None:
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


PR_SET_DUMPABLE = 4


def _others(keep: set[int]) -> list[int]:
    """The processes of this PID namespace but ``keep``, the zygote and the sandbox's init."""
    mine = {1, os.getpid()} | keep
    return [int(e) for e in os.listdir("/proc") if e.isdigit() and int(e) not in mine]


def _cpu(pids: list[int]) -> float:
    total = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat", "rb") as f:
                total += sum(int(x) for x in f.read().rsplit(b")", 1)[1].split()[11:15])
        except (OSError, ValueError, IndexError):
            continue
    return total / os.sysconf("SC_CLK_TCK")


def _empty(folder: str) -> None:
    import shutil

    for entry in os.listdir(folder) if os.path.isdir(folder) else []:
        path = os.path.join(folder, entry)
        try:
            if os.path.isdir(path) and not os.path.islink(path):
                shutil.rmtree(path, ignore_errors=True)
            else:
                os.unlink(path)
        except OSError:
            pass


def _children_cpu() -> float:
    times = os.times()
    return times.children_user + times.children_system


def _own_cpu() -> float:
    times = os.times()
    return times.user + times.system


def _reset(statuses: dict, spent: dict) -> dict:
    """Kill and reap every process of the sandbox but the zygote and init; empty /tmp and /dev/shm.
    The CPU time since the last reset: of the processes killed, of the workers reaped, and the
    zygote's own (its imports, for the first). ``spent``: the zygote's and its children's CPU
    times at the last reset."""
    import signal
    import time

    cpu = _cpu(_others(set())) + _children_cpu() - spent["children"] + _own_cpu() - spent["own"]
    deadline = time.monotonic() + 10
    while _others(set()) and time.monotonic() < deadline:
        try:
            os.kill(-1, signal.SIGKILL)   # every process this uid may signal here, but the caller and init
        except OSError:
            pass
        _reap(statuses)
        time.sleep(0.01)
    _reap(statuses)
    for folder in ("/tmp", "/dev/shm"):
        _empty(folder)
    _remove_ipc()
    spent.update(children=_children_cpu(), own=_own_cpu())   # those just killed were counted alive
    return {"cpu": cpu, "left": len(_others(set()))}


IPC_RMID = 0


def _remove_ipc() -> None:
    """Remove the System V shared memory, semaphores and message queues left in the sandbox's IPC
    namespace."""
    import ctypes

    libc = ctypes.CDLL(None)
    for kind, remove in (("shm", lambda i: libc.shmctl(i, IPC_RMID, None)),
                         ("sem", lambda i: libc.semctl(i, 0, IPC_RMID)),
                         ("msg", lambda i: libc.msgctl(i, IPC_RMID, None))):
        try:
            with open(f"/proc/sysvipc/{kind}", encoding="ascii") as f:
                rows = f.read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            fields = row.split()
            if len(fields) > 1 and fields[1].isdigit():
                remove(int(fields[1]))


def _reap(statuses: dict) -> None:
    while True:
        try:
            pid, code = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        statuses[pid] = os.waitstatus_to_exitcode(code)


def _fork_worker(sock, fds: list[int], request: dict, warm_signals: dict) -> int:
    import signal

    pid = os.fork()
    if pid:
        for fd in fds:
            os.close(fd)
        return pid
    try:
        sock.close()
        for sig, handler in warm_signals.items():
            signal.signal(sig, handler)
        os.setsid()
        tree = str(request["tree"])
        os.environ["HW2_DATA"] = f"{tree}/data"
        run_worker(tree, fds[0], fds[1], [str(m) for m in request.get("preload", [])])
    finally:
        os._exit(0)


def zygote(sock_fd: int, warm: list[str]) -> None:
    import ctypes
    import json
    import signal
    import socket

    with open("/proc/1/cmdline", "rb") as f:   # the PID namespace's init: bwrap's, in the sandbox
        if b"bwrap" not in f.read():
            raise SystemExit("worker.py --zygote runs only in the grader's sandbox (it kills every process it can)")
    ctypes.CDLL(None).prctl(PR_SET_DUMPABLE, 0, 0, 0, 0)
    defaults = {}
    for sig in signal.valid_signals():
        if sig in (signal.SIGKILL, signal.SIGSTOP, signal.SIGCHLD):
            continue
        try:
            defaults[sig] = signal.signal(sig, signal.SIG_IGN)
        except (OSError, ValueError):
            pass
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    for name in warm:
        try:
            importlib.import_module(name)
        except BaseException:  # noqa: BLE001, S110 - a library that does not import is imported again by the worker
            pass
    sock = socket.socket(fileno=sock_fd)
    statuses: dict[int, int] = {}
    spent = {"children": _children_cpu(), "own": 0.0}
    sock.send(json.dumps({"id": 0, "ready": True}).encode())
    while True:
        try:
            data, fds, _, _ = socket.recv_fds(sock, 1 << 16, 2)
        except OSError:
            return
        if not data:
            return
        try:
            request = json.loads(data)
            kind = request["kind"]
        except (ValueError, KeyError, TypeError):
            for fd in fds:
                os.close(fd)
            continue
        reply = {"id": request.get("id")}
        if kind == "start" and len(fds) == 2:
            reply["pid"] = _fork_worker(sock, fds, request, defaults)
        elif kind == "status":
            _reap(statuses)
            reply["code"] = statuses.get(request.get("pid"))
        elif kind == "count":
            reply["count"] = len(_others({request.get("pid")}))
        elif kind == "reset":
            reply.update(_reset(statuses, spent))
            statuses.clear()
        else:
            for fd in fds:
                os.close(fd)
        sock.send(json.dumps(reply).encode())


if __name__ == "__main__":
    main()
