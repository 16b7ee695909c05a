"""The worker's sandbox: bubblewrap (``bwrap``) with an unprivileged user and resource limits.

What the worker sees is a new root holding read-only only: ``/usr`` (and the ``/lib``, ``/bin``
links), the Python installation, the virtual environment's folder, and the spliced student tree
at ``/submission`` (the handout's student version of every file, the submission's regions spliced
in: no hidden tests, no key, no instructor tree). ``/tmp`` is a small private tmpfs. It runs in new
PID, network, IPC and UTS namespaces (no network at all, no other process visible) as uid/gid 65534
with every capability dropped, and dies with the judge.

Limits (``setrlimit``, inherited through bwrap): CPU time :data:`CPU_SECONDS`, address space
:data:`ADDRESS_SPACE` (torch imports within it with one thread per pool, ``OMP_NUM_THREADS=1``,
``MALLOC_ARENA_MAX=2``), :data:`PROCESSES` processes and threads of uid 65534, files of at most
:data:`FILE_SIZE` bytes; ``/tmp`` holds :data:`TMP_SIZE` bytes.

A class graded by judge servers keeps one such sandbox per job over a job folder (bound at
:data:`MOUNT`, holding only the submission being graded) for a zygote that forks each
submission's worker (:class:`hw2lib.handout.remote.Zygote`); between two submissions it kills
every other process of the sandbox and empties ``/tmp``.

As root, bwrap builds the namespaces and ``setpriv`` drops to uid 65534; as another user, bwrap's
user namespace maps the caller to uid 65534 (that needs unprivileged user namespaces). Where
neither works, :func:`unavailable` says why and `hw2 grade --hidden` refuses.
"""

from __future__ import annotations

import functools
import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

CPU_SECONDS = 900
ADDRESS_SPACE = 4 << 30
PROCESSES = 256
FILE_SIZE = 64 << 20
TMP_SIZE = 256 << 20
UID = 65534
MOUNT = "/submission"


def die_with_parent() -> None:
    """Run in a child before exec: it is killed when the process that started it dies (Linux)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def set_limits() -> None:
    """Run in the child before bwrap: the limits every process of the sandbox inherits."""
    die_with_parent()
    for name, value in ((resource.RLIMIT_CPU, CPU_SECONDS), (resource.RLIMIT_AS, ADDRESS_SPACE),
                        (resource.RLIMIT_NPROC, PROCESSES), (resource.RLIMIT_FSIZE, FILE_SIZE),
                        (resource.RLIMIT_CORE, 0)):
        resource.setrlimit(name, (value, value))


def _dirs_above(path: Path) -> list[str]:
    """``--dir`` for every folder above ``path`` (mode 0755, whatever the real folder's mode: the
    interpreter may live in root's 0700 home), /tmp itself excepted (the sandbox's own)."""
    args = []
    for parent in reversed(path.parents):
        if str(parent) not in ("/", "/tmp"):
            args += ["--perms", "0755", "--dir", str(parent)]
    return args


def python_roots() -> list[Path]:
    """The folders the interpreter needs: its installation and the virtual environment."""
    roots = {Path(sys.base_prefix).resolve(), Path(sys.prefix)}
    return sorted(roots)


def command(tree: Path, argv: list[str], *, hide: list[Path] = ()) -> list[str]:
    """The bwrap command running ``argv`` over the spliced ``tree`` (mounted at :data:`MOUNT`).
    ``hide`` are folders inside the bound ones to cover with an empty tmpfs (an installed hw2lib)."""
    bwrap = shutil.which("bwrap")
    # /tmp first: the interpreter or the virtual environment may live below it, bound on top
    cmd = [bwrap, "--perms", "1777", "--size", str(TMP_SIZE), "--tmpfs", "/tmp", "--ro-bind", "/usr", "/usr"]
    for link in ("lib", "lib64", "bin", "sbin"):
        target = os.readlink(f"/{link}") if os.path.islink(f"/{link}") else None
        if target:
            cmd += ["--symlink", target, f"/{link}"]
        elif os.path.isdir(f"/{link}"):
            cmd += ["--ro-bind", f"/{link}", f"/{link}"]
    for root in python_roots():
        cmd += _dirs_above(root) + ["--ro-bind", str(root), str(root)]
    for folder in hide:
        cmd += ["--tmpfs", str(folder)]
    for etc in ("/etc/ld.so.cache", "/etc/localtime"):
        if os.path.exists(etc):
            cmd += ["--ro-bind", etc, etc]
    cmd += ["--ro-bind", str(tree), MOUNT, "--proc", "/proc", "--dev", "/dev",
            "--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts",
            "--unshare-cgroup-try", "--die-with-parent", "--new-session", "--chdir", MOUNT,
            "--setenv", "HOME", "/tmp", "--setenv", "TMPDIR", "/tmp"]
    if os.geteuid() == 0:
        setpriv = shutil.which("setpriv") or "/usr/bin/setpriv"
        return cmd + ["--", setpriv, f"--reuid={UID}", f"--regid={UID}", "--clear-groups", "--inh-caps=-all",
                      "--bounding-set=-all", "--no-new-privs", "--", *argv]
    return cmd + ["--unshare-user", "--uid", str(UID), "--gid", str(UID), "--cap-drop", "ALL", "--", *argv]


@functools.cache
def unavailable() -> str | None:
    """None when the sandbox works here, else one line saying why not."""
    if not sys.platform.startswith("linux"):
        return f"the grader's sandbox needs Linux (this is {sys.platform})"
    if shutil.which("bwrap") is None:
        return "bubblewrap is not installed (apt-get install bubblewrap): the grader needs it to sandbox student code"
    if os.geteuid() == 0 and shutil.which("setpriv") is None and not os.path.exists("/usr/bin/setpriv"):
        return "setpriv (util-linux) is missing: the grader cannot drop to an unprivileged user"
    probe = Path(sys.prefix)
    cmd = command(probe, [sys.executable, "-I", "-c", "import os; print(os.getuid())"])
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=60, preexec_fn=set_limits)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"the sandbox does not start: {err}"
    if done.returncode != 0 or done.stdout.strip() != str(UID):
        detail = (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[-1]
        why = "no user namespaces for this user" if os.geteuid() != 0 else "bwrap failed"
        return f"the sandbox does not start ({why}: {detail})"
    return None
