"""The judge's side of the judge/worker split: student functions that run in a worker process.

:func:`install` replaces every student function of the judge's ``hw2lib`` (each function or method
holding a solution region, found by :func:`student_targets`, plus the library entries a check
needs run where the student's code is: :data:`hw2lib.handout.checks.REMOTE_LIBRARY`) with a proxy
that sends its arguments to a :class:`Worker` and returns the worker's result. The original's code
is replaced as well, so a solution can never run in the judge by an overlooked reference.

A call that the worker cannot answer -- it crashed, exited, hung past the part's time, hit a
sandbox limit, or sent anything but a well-formed reply -- raises :class:`WorkerFailed` with one
line; the worker is then discarded and the next call starts a fresh one. A stub's
``NotImplementedError`` comes back as ``NotImplementedError``; any other error in the student's
code as :class:`StudentError`. Object arguments (``self`` included) get the attributes the worker
left on them copied back (plain data only), graphs the subscriptions the call made.
"""

from __future__ import annotations

import ast
import importlib.abc
import importlib.machinery
import itertools
import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import time
import types
from pathlib import Path

from hw2lib.handout import markers, protocol, sandbox

WORKER = Path(__file__).with_name("worker.py")
START_TIMEOUT = 120.0


class OutputPath(type(Path())):
    """A path a check hands a student function to write (writeCalibrationYaml's): under `hw2 grade`
    the worker writes its own file and the judge gets the text back and writes it here. Any other
    path is only a name to the worker."""


class WorkerFailed(Exception):
    """The worker did not answer a call (one line: what happened)."""


class StudentError(Exception):
    """An exception raised by the student's code in the worker: ``Type: first line``."""


def student_targets(tree: Path) -> list[str]:
    """``module:Qual.name`` of every function or method of ``tree/hw2lib`` holding a solution region."""
    targets = []
    for path in sorted((Path(tree) / "hw2lib").rglob("*.py")):
        try:
            text = path.read_text(encoding="utf-8")
            if "### BEGIN SOLUTION" not in text:
                continue
            tree_ast = ast.parse(text)
        except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
            continue   # it does not import either: its parts are wrong with the import error
        lines = text.splitlines()
        begins = [i + 1 for i, line in enumerate(lines) if markers.SOLUTION_BEGIN.match(line)]
        module = ".".join(path.relative_to(tree).with_suffix("").parts)
        for lineno in begins:
            qual = _enclosing(tree_ast, lineno)
            if qual and f"{module}:{qual}" not in targets:
                targets.append(f"{module}:{qual}")
    return targets


def _enclosing(node, lineno: int, prefix: str = "") -> str | None:
    best = None
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            if child.lineno <= lineno <= child.end_lineno:
                name = f"{prefix}{child.name}"
                inner = _enclosing(child, lineno, name + ".")
                if inner:
                    return inner
                if not isinstance(child, ast.ClassDef):
                    best = name
    return best


def worker_env(root: str) -> dict[str, str]:
    """The environment of a worker whose tree is at ``root``."""
    return {"PATH": "/usr/bin:/bin", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MALLOC_ARENA_MAX": "2",
            "MPLBACKEND": "Agg", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "LANG": "C.UTF-8",
            "HW2_DATA": f"{root}/data", "PYTHONDONTWRITEBYTECODE": "1", "TQDM_DISABLE": "1"}


# Third-party libraries the student's modules and the functions the checks call in the worker import
# (every module a full grade's worker has beyond the zygote's own, but hw2lib's: the ROS 2 Humble
# type store that hw2lib.ros.messages builds on, and yaml for the calibration file), imported once by
# a zygote for its workers.
WARM = ["numpy", "cv2", "torch", "torch.nn.functional", "rosbags.typesys", "rosbags.typesys.stores.ros2_humble",
        "tqdm", "yaml"]


class Zygote:
    """A pre-warmed parent of sandboxed workers (``worker.py --zygote``): one sandbox over a job
    folder, whose submissions' trees are graded one after the other, each by a worker forked for
    it. Between two submissions :meth:`request` ``("reset")`` kills every process of the sandbox
    but the zygote and empties its ``/tmp``; a zygote that does not answer is stopped (the next
    submission starts it again, or its worker is a fresh sandbox of its own)."""

    REPLY_SECONDS = 30.0

    def __init__(self, folder: Path, *, hide: list[Path] = (), warm: list[str] = WARM):
        self.folder, self.hide, self.warm = Path(folder), list(hide), list(warm)
        self.proc: subprocess.Popen | None = None
        self.sock: socket.socket | None = None
        self.ids = itertools.count(1)
        self.ready, self.owner = False, os.getpid()

    def start(self) -> None:
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        shutil.copyfile(WORKER, self.folder / "worker.py")
        argv = [sys.executable, "-I", "-B", f"{sandbox.MOUNT}/worker.py", "--zygote", str(theirs.fileno()),
                ",".join(self.warm)]
        self.proc = subprocess.Popen(sandbox.command(self.folder, argv, hide=self.hide), stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, pass_fds=(theirs.fileno(),),
                                     env=worker_env(sandbox.MOUNT), cwd=str(self.folder), start_new_session=True,
                                     preexec_fn=sandbox.set_limits)
        theirs.close()
        self.sock, self.ready, self.owner = ours, False, os.getpid()

    def alive(self) -> bool:
        """Running (in a process forked from the one that started it: as far as it knows)."""
        if self.proc is None or self.sock is None:
            return False
        return os.getpid() != self.owner or self.proc.poll() is None

    def wait_ready(self) -> bool:
        """Wait for the zygote's first message (its imports done); False (and stopped) without it."""
        if self.ready:
            return self.alive()
        self.ready = self._reply(0, START_TIMEOUT) is not None
        return self.ready

    def inside(self, tree: Path) -> str | None:
        """Where ``tree`` is in the zygote's sandbox (None when it is not in the job folder)."""
        try:
            return f"{sandbox.MOUNT}/{Path(tree).resolve().relative_to(self.folder.resolve()).as_posix()}"
        except ValueError:
            return None

    def request(self, kind: str, fds=(), timeout: float = REPLY_SECONDS, **fields) -> dict | None:
        """The zygote's reply to one request, or None (the zygote is then stopped)."""
        if not self.alive() or not self.wait_ready():
            return None
        rid = next(self.ids)
        try:
            socket.send_fds(self.sock, [json.dumps({"id": rid, "kind": kind, **fields}).encode()], list(fds))
        except OSError:
            self.stop()
            return None
        return self._reply(rid, timeout)

    def _reply(self, rid: int, timeout: float) -> dict | None:
        deadline = time.monotonic() + timeout
        while True:   # a reply to another id (of a judge killed while it waited) is skipped
            ready, _, _ = select.select([self.sock], [], [], max(deadline - time.monotonic(), 0.0))
            try:
                data = self.sock.recv(1 << 16) if ready else b""
                reply = json.loads(data) if data else None
            except (OSError, ValueError):
                reply = None
            if not isinstance(reply, dict):
                self.stop()
                return None
            if reply.get("id") == rid:
                return reply

    def stop(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None
        if self.proc is not None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            if os.getpid() == self.owner:
                self.proc.wait()
            self.proc = None
        self.ready = False


class _ZygoteChild:
    """A worker forked by a :class:`Zygote`, as far as :class:`Worker` needs a process."""

    def __init__(self, zygote: Zygote, pid: int):
        self.zygote, self.pid, self.returncode = zygote, pid, None

    def poll(self):
        if self.returncode is None:
            reply = self.zygote.request("status", pid=self.pid)
            code = -signal.SIGKILL if reply is None else reply.get("code")
            self.returncode = code if isinstance(code, int) else None
        return self.returncode

    def wait(self, timeout: float | None = None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() > deadline:
                raise subprocess.TimeoutExpired("worker", timeout)
            time.sleep(0.02)
        return self.returncode


class Worker:
    """One worker process over a student tree, sandboxed or not; started on the first call. With
    ``zygote``, a sandboxed worker is forked by it when it can (else a sandbox of its own)."""

    def __init__(self, tree: Path, *, sandboxed: bool, hide: list[Path] = (), zygote: Zygote | None = None):
        self.tree, self.sandboxed, self.hide = Path(tree), sandboxed, list(hide)
        self.zygote = zygote if sandboxed else None
        self.proc: subprocess.Popen | None = None
        self.ready = False
        self.starts = 0
        self.ids = itertools.count(1)
        self.deadline: float | None = None   # set by the judge per part
        self.limit: float | None = None
        self.preload: list[str] = []
        self.expected = 2 if sandboxed else 0   # below bwrap: its init and the worker
        self.cpu_seconds = 0.0     # CPU time of the workers stopped so far (imports and student code)
        self.ready_seconds = 0.0   # from each start to its first frame read
        self.started_at = 0.0
        self.forked = 0            # of the starts, those forked by the zygote

    def start(self) -> None:
        req_r, req_w = os.pipe()
        rep_r, rep_w = os.pipe()
        inside = self.zygote.inside(self.tree) if self.zygote is not None else None
        reply = self.zygote.request("start", fds=(req_r, rep_w), tree=inside, preload=self.preload) if inside else None
        if reply is not None and isinstance(reply.get("pid"), int):
            self.proc, self.expected = _ZygoteChild(self.zygote, reply["pid"]), 0
            self.forked += 1
        else:
            self.proc, self.expected = self._popen(req_r, rep_w), 2 if self.sandboxed else 0
        os.close(req_r)
        os.close(rep_w)
        os.set_blocking(req_w, False)   # writes wait in select, with the part's deadline
        self.starts += 1
        self.started_at = time.monotonic()
        self.req, self.rep, self.ready = req_w, rep_r, False

    def _popen(self, req_r: int, rep_w: int) -> subprocess.Popen:
        root = sandbox.MOUNT if self.sandboxed else str(self.tree)
        worker = f"{root}/hw2lib/handout/worker.py"
        argv = [sys.executable, "-I", "-B", worker, root, str(req_r), str(rep_w), ",".join(self.preload)]
        cmd = sandbox.command(self.tree, argv, hide=self.hide) if self.sandboxed else argv
        return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                pass_fds=(req_r, rep_w), env=worker_env(root), cwd=str(self.tree),
                                start_new_session=True,
                                preexec_fn=sandbox.set_limits if self.sandboxed else sandbox.die_with_parent)

    def _handshake(self) -> None:
        """Wait for the worker's first frame (its imports done): start-up is not the part's time."""
        part_deadline, started = self.deadline, time.monotonic()
        self.deadline = started + START_TIMEOUT
        try:
            hello, _ = protocol.read_frame(self.rep, read=self._read)
        except TimeoutError:
            self.stop()
            raise WorkerFailed(f"the worker did not start within {START_TIMEOUT:.0f} s") from None
        except (EOFError, OSError, protocol.ProtocolError):
            line = self._exit_line()
            self.stop()
            raise WorkerFailed(f"the worker did not start ({line})") from None
        finally:   # the part's own time starts once the first worker is up; a restart is the part's time
            first = self.starts == 1
            self.deadline = None if part_deadline is None else part_deadline + (
                time.monotonic() - started if first else 0.0)
        self.ready_seconds += time.monotonic() - self.started_at
        if hello.get("ready") is not True:
            self.stop()
            raise WorkerFailed("the worker did not start (an unexpected first frame)")
        self.ready = True

    def stop(self) -> None:
        if self.proc is None:
            return
        for fd in (self.req, self.rep):
            try:
                os.close(fd)
            except OSError:
                pass
        if isinstance(self.proc, _ZygoteChild):   # every process of the zygote's sandbox but the zygote
            reply = self.zygote.request("reset")
            cpu = reply.get("cpu") if reply is not None else 0.0
            self.cpu_seconds += cpu if isinstance(cpu, int | float) else 0.0
            self.proc = None
            return
        self.cpu_seconds += _cpu_seconds([self.proc.pid, *self._below()])
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.proc.wait()
        self.proc = None

    def limit_hit(self, message: str) -> str:
        """The sandbox limit an error message points at, as a phrase to append ("" for none)."""
        if not self.sandboxed:
            return ""
        if message.startswith("MemoryError"):
            return f" (the sandbox's memory limit, {sandbox.ADDRESS_SPACE >> 30} GB of address space)"
        if message.startswith("BlockingIOError") or "Resource temporarily unavailable" in message:
            return f" (the sandbox's process limit, {sandbox.PROCESSES})"
        if message.startswith("OSError: [Errno 27]") or "File too large" in message:
            return f" (the sandbox's file size limit, {sandbox.FILE_SIZE >> 20} MB)"
        return ""

    def descendants(self) -> int:
        """How many processes the worker's process tree has below its first (0 when not running);
        for a zygote's worker, how many processes its sandbox has besides the two."""
        if isinstance(self.proc, _ZygoteChild):
            reply = self.zygote.request("count", pid=self.proc.pid)
            count = reply.get("count") if reply is not None else None
            return count if isinstance(count, int) else 1 << 20
        return len(self._below()) if self.proc is not None else 0

    def _below(self) -> list[int]:
        """The processes of the worker's process tree below its first."""
        children: dict[int, list[int]] = {}
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/stat", "rb") as f:
                    ppid = int(f.read().rsplit(b")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry))
        found, todo = [], list(children.get(self.proc.pid, []))
        while todo:
            pid = todo.pop()
            found.append(pid)
            todo += children.get(pid, [])
        return found

    def prune(self) -> None:
        """Stop the worker if the student's code left processes behind (a fork, a thread-less child):
        the next part gets a fresh one."""
        if self.proc is not None and (self.proc.poll() is not None or self.descendants() > self.expected):
            self.stop()

    def _exit_line(self) -> str:
        try:
            code = self.proc.wait(timeout=5) if self.proc else None
        except subprocess.TimeoutExpired:
            code = None
        if code is not None and code < 0:
            sig = signal.Signals(-code).name
            limit = {"SIGXCPU": f"the sandbox's CPU time limit, {sandbox.CPU_SECONDS} s",
                     "SIGXFSZ": f"the sandbox's file size limit, {sandbox.FILE_SIZE >> 20} MB",
                     "SIGKILL": "killed", "SIGSEGV": "Segmentation fault", "SIGABRT": "aborted"}
            return f"crashed: the worker died of {sig} ({limit.get(sig, 'a signal')})"
        if code is None:
            return "crashed: the worker closed its reply pipe"
        return f"crashed: the student's code ended the worker (exit status {code})"

    def _read(self, fd: int, n: int) -> bytes:
        timeout = None if self.deadline is None else self.deadline - time.monotonic()
        if timeout is not None and timeout <= 0:
            raise TimeoutError
        ready, _, _ = select.select([fd], [], [], timeout)
        if not ready:
            raise TimeoutError
        return os.read(fd, n)

    def _write(self, fd: int, data) -> int:
        """``os.write`` that gives up at the part's deadline (a worker that stops reading)."""
        timeout = None if self.deadline is None else self.deadline - time.monotonic()
        if timeout is not None and timeout <= 0:
            raise TimeoutError
        _, ready, _ = select.select([], [fd], [], timeout)
        if not ready:
            raise TimeoutError
        try:
            return os.write(fd, data[:65536])
        except BlockingIOError:
            return 0

    def _call_back(self, request: dict, blobs, handles: list) -> None:
        """Run a method of a judge-side object that the student's code called in the worker."""
        handle, name = request.get("callback"), request.get("method")
        obj = handles[handle] if isinstance(handle, int) and 0 <= handle < len(handles) else None
        allowed = getattr(type(obj), "__hw2_judge_side__", ()) if obj is not None else ()
        if name not in allowed:
            raise protocol.ProtocolError(f"a call back of {name!r}, which the judge does not offer")
        dec = protocol.Decoder(blobs, trusted_classes=False)
        args, kwargs = dec.value(request.get("args")), dec.value(request.get("kwargs"))
        if not (isinstance(args, list) and isinstance(kwargs, dict) and all(isinstance(k, str) for k in kwargs)):
            raise protocol.ProtocolError("a call back without its arguments")
        try:
            result = getattr(obj, name)(*args, **kwargs)
            head, rblobs = protocol.encode(result)
            answer = {"ok": True, "result": head}
        except Exception as err:  # noqa: BLE001 - the stand-in refused the student's arguments
            answer, rblobs = {"ok": False, "error": f"{type(err).__name__}: {err}"[:300]}, []
        protocol.write_frame(self.req, answer, rblobs, write=self._write)

    def call(self, target: str, args: tuple, kwargs: dict, *, track: list[str], outputs: dict):
        """Run ``target`` on the worker: the decoded reply header, its decoder and its blobs."""
        handles: list = []
        try:
            enc = protocol.Encoder(handles)
            head, blobs = enc.value([list(args), kwargs]), enc.blobs
        except protocol.Unencodable as err:
            raise WorkerFailed(f"the grader cannot send this call's inputs to the worker ({err})") from None
        if self.proc is None:
            self.start()
        if not self.ready:
            self._handshake()
        rid = next(self.ids)
        try:
            protocol.write_frame(self.req, {"id": rid, "target": target, "args": head[0], "kwargs": head[1],
                                            "track": track, "outputs": outputs}, blobs, write=self._write)
            while True:
                reply, rblobs = protocol.read_frame(self.rep, read=self._read)
                if "callback" not in reply:
                    break
                self._call_back(reply, rblobs, handles)
        except TimeoutError:
            self.stop()
            after = f" after {self.limit:.0f} s" if self.limit else ""
            raise WorkerFailed(f"timed out{after} (the time limit of this part)") from None
        except (EOFError, BrokenPipeError, OSError):
            line = self._exit_line()
            self.stop()
            raise WorkerFailed(line) from None
        except protocol.ProtocolError as err:
            self.stop()
            raise WorkerFailed(f"the worker sent a malformed reply ({err})") from None
        if reply.get("id") != rid or not isinstance(reply.get("ok"), bool):
            self.stop()
            raise WorkerFailed("the worker sent a reply that does not answer the call")
        return reply, rblobs


def _cpu_seconds(pids: list[int]) -> float:
    """User and system CPU time of ``pids`` and of the children they have reaped (Linux ``/proc``)."""
    ticks, total = os.sysconf("SC_CLK_TCK"), 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat", "rb") as f:
                fields = f.read().rsplit(b")", 1)[1].split()
            total += sum(int(x) for x in fields[11:15])   # utime, stime, cutime, cstime
        except (OSError, ValueError, IndexError):
            continue
    return total / ticks


class Remote:
    """The proxies' shared state: the current worker and the judge's graph rebuilding."""

    def __init__(self, worker: Worker):
        self.worker = worker
        self.calls = 0

    def call(self, target: str, *args, **kwargs):
        self.calls += 1
        track = [str(i) for i, a in enumerate(args) if _is_object(a)] + [k for k, a in kwargs.items() if _is_object(a)]
        outputs = {str(i): f"{i}" for i, a in enumerate(args) if isinstance(a, OutputPath)}
        outputs.update({k: k for k, a in kwargs.items() if isinstance(a, OutputPath)})
        reply, blobs = self.worker.call(target, args, kwargs, track=track, outputs=outputs)
        if not reply["ok"]:
            message = "".join(c if c.isprintable() else " " for c in str(reply.get("error", ""))[:400])
            if reply.get("kind") == "not_implemented":
                raise NotImplementedError(message)
            raise StudentError((message or "an error") + self.worker.limit_hit(message))
        dec = protocol.Decoder(blobs, trusted_classes=False)
        try:
            result = dec.value(reply.get("result"))
            states = reply.get("states", [])
            graphs = reply.get("graphs", [])
            files = reply.get("files", {})
            if not (isinstance(states, list) and len(states) == len(track) and isinstance(graphs, list)
                    and isinstance(files, dict)):
                raise protocol.ProtocolError("a reply without its states")
            for key, state in zip(track, states, strict=True):
                obj = args[int(key)] if key.isdigit() else kwargs[key]
                _copy_back(dec, obj, state)
            targets = [a for a in list(args) + list(kwargs.values()) if _is_object(a)]
            _replay_graphs(targets, graphs)
            for key, token in outputs.items():
                path = args[int(key)] if key.isdigit() else kwargs[key]
                text = files.get(token)
                if isinstance(text, str):
                    Path(path).write_text(text[: 1 << 20], encoding="utf-8")
        except (protocol.ProtocolError, TypeError, ValueError, KeyError) as err:
            self.worker.stop()
            raise WorkerFailed(f"the worker sent a malformed reply ({err})") from None
        return result


def _is_object(a) -> bool:
    if a is None or isinstance(a, bool | int | float | str | bytes | list | tuple | dict | os.PathLike):
        return False
    if getattr(type(a), "__hw2_judge_side__", None):
        return False   # it stays in the judge: nothing to copy back
    if type(a).__module__.split(".")[0] in ("numpy", "torch", "rosbags", "builtins"):
        torch = sys.modules.get("torch")
        return torch is not None and isinstance(a, torch.nn.Module)
    return hasattr(a, "__dict__")


def _copy_back(dec: protocol.Decoder, obj, state) -> None:
    torch = sys.modules.get("torch")
    if torch is not None and isinstance(obj, torch.nn.Module):
        dec.update_module(obj, state)
        return
    if not isinstance(state, dict):
        raise protocol.ProtocolError("an object's state is not a mapping")
    for k, raw in state.items():
        k = str(k)
        if k.startswith("_") or protocol.is_graph(getattr(obj, k, None)) or callable(getattr(type(obj), k, None)):
            continue
        if _plain_kind(getattr(obj, k, None)) is False:
            continue   # never over an object of the judge's (a module, a stand-in)
        try:
            v = dec.value(raw, 1)
        except protocol.ProtocolError:
            continue   # not data: left behind
        if not _plain(v):
            continue
        try:
            setattr(obj, k, v)
        except (AttributeError, TypeError):
            continue


def _plain(v, depth: int = 0) -> bool:
    """Numbers, strings, arrays, tensors, and lists, tuples and dicts of them."""
    import numpy as np

    torch = sys.modules.get("torch")
    if v is None or isinstance(v, bool | int | float | str | np.ndarray | np.generic):
        return True
    if torch is not None and isinstance(v, torch.Tensor) and not isinstance(v, torch.nn.Parameter):
        return True
    if isinstance(v, list | tuple) and depth < 4 and not hasattr(type(v), "_fields"):
        return all(_plain(x, depth + 1) for x in v)
    if isinstance(v, dict) and depth < 4:
        return all(_plain(k, depth + 1) and _plain(x, depth + 1) for k, x in v.items())
    return False


def _plain_kind(v) -> bool | None:
    """False when the judge's current value is an object that plain data must not replace."""
    return None if v is None or _plain(v) else False


def _replay_graphs(objects, graphs) -> None:
    """Advertise and subscribe on the judge's graphs what the worker's call did (callbacks are the
    judge's own bound methods of the same name)."""
    owners = [(o, v) for o in objects for v in vars(o).values() if protocol.is_graph(v)]
    if len(graphs) > len(owners):
        graphs = graphs[:len(owners)]
    for (owner, graph), calls in zip(owners, graphs, strict=False):
        if not isinstance(calls, list):
            raise protocol.ProtocolError("graph calls are not a list")
        for call in calls[:200]:
            if not isinstance(call, list) or not call or not all(isinstance(x, str | None) for x in call):
                raise protocol.ProtocolError("a graph call is not a list of names")
            if call[0] == "advertise" and len(call) == 4:
                graph.advertise(call[1], call[2], call[3])
            elif call[0] == "subscribe" and len(call) == 5:
                callback = getattr(owner, call[2], None) if call[2] and not call[2].startswith("_") else None
                if callable(callback):
                    graph.subscribe(call[1], callback, call[3], call[4])


def _proxy(remote: Remote, target: str, original):
    def proxy(*args, **kwargs):
        return remote.call(target, *args, **kwargs)

    proxy.__name__, proxy.__qualname__ = original.__name__, original.__qualname__
    proxy.__doc__, proxy.__wrapped_target__ = original.__doc__, target
    return proxy


def _poisoned(*args, **kwargs):
    raise RuntimeError("the grader reached a solution in the judge (a student function was not proxied)")


class _ProxyOnImport(importlib.abc.MetaPathFinder):
    """Installs the proxies of a module's targets the moment it is imported (before any other
    module can take a name from it), for modules the judge has not imported yet."""

    def __init__(self, remote: Remote, targets: list[str]):
        self.remote = remote
        self.pending: dict[str, list[str]] = {}
        for t in targets:
            self.pending.setdefault(t.partition(":")[0], []).append(t)

    def find_spec(self, name, path=None, target=None):
        if name not in self.pending:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None:
            return spec
        loader, finder = spec.loader, self

        class Loader(importlib.abc.Loader):
            def create_module(self, spec):
                return loader.create_module(spec)

            def exec_module(self, module):
                loader.exec_module(module)
                install(finder.remote, finder.pending.pop(name, []))

        spec.loader = Loader()
        return spec


def install_lazily(remote: Remote, targets: list[str]) -> None:
    """:func:`install` the targets of modules already imported now, and those of the others when
    they are imported."""
    now = [t for t in targets if t.partition(":")[0] in sys.modules]
    install(remote, now)
    later = [t for t in targets if t not in now]
    if later:
        sys.meta_path.insert(0, _ProxyOnImport(remote, later))


def install(remote: Remote, targets: list[str]) -> list[str]:
    """Replace every target of the loaded ``hw2lib`` with its proxy; return the targets replaced."""
    import importlib

    done = []
    for target in targets:
        module_name, _, qual = target.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            if err.name == module_name:   # a tree without that problem (nothing of it can run)
                continue
            raise
        owner, *path = [module, *qual.split(".")]
        for name in path[:-1]:
            owner = getattr(owner, name)
        original = getattr(owner, path[-1])
        proxy = _proxy(remote, target, original)
        setattr(owner, path[-1], proxy)
        for mod in list(sys.modules.values()):   # references taken by `from ... import name`
            if isinstance(mod, types.ModuleType) and (mod.__name__ or "").startswith("hw2lib"):
                for key, value in list(vars(mod).items()):
                    if value is original:
                        setattr(mod, key, proxy)
        code = getattr(original, "__code__", None)
        if code is not None and not code.co_freevars:
            original.__code__ = _poisoned.__code__
        done.append(target)
    return done
