"""``python -m <module> ...`` for the tests, from an interpreter that has imported the heavy libraries once.

A fresh ``python -m tracking_rl.train`` spends seconds importing torch, tensordict and torchrl before the app's
first line (``python -X importtime -c "import torchrl"``: 11-29 s on this 2-core machine with both cores busy),
and the suite starts about two hundred such commands.
``run`` and ``Popen`` here are ``subprocess.run`` and ``subprocess.Popen`` with the same arguments and results;
a command of the form ``[sys.executable, "-m", module, *args]`` is started by a fork server instead of a new
interpreter. The server (one per test process, started on first use, gone with it) imports ``PRELOAD`` and
nothing of this project, so each command imports the working tree's code afresh; for each command it forks a
child that becomes ``python -m module args``:

* ``sys.argv``, ``sys.path[0]`` (the working directory, as ``-m`` puts it) and ``PYTHONPATH``'s entries after it,
  ``os.environ``, the working directory, the three standard streams (the caller's files, pipes or ``DEVNULL``),
  the signal dispositions of a fresh interpreter, a new session when ``start_new_session``;
* an uncaught exception prints its traceback and exits 1, ``SystemExit`` exits with its code, an uncaught
  ``KeyboardInterrupt`` ends the process by SIGINT, as the interpreter does; atexit handlers run;
* ``returncode`` is the exit status as ``subprocess`` reports it (negative: the signal that ended it), ``pid`` is the
  child's own (signals sent to it reach the app).

* joblib's loky workers (``hydra/launcher=parallel``) are forks of the command too (loky's ``fork`` start method),
  not new interpreters importing torch again; ``TRACKING_RL_TEST_LOKY_FORK=0`` in the command's environment gives it
  loky's own start (``tests/test_sweeps.py``'s kill test, which finds the workers by their command line).

What a fork cannot give, a real subprocess does: a command with interpreter options (``-X importtime``, ``-c``),
every command when ``TRACKING_RL_TEST_FRESH=1`` (the whole suite as before), and environment variables that the
preloaded libraries read at import time (``FRESH_ENV``: a command that sets one to another value than the
server's runs as a real subprocess). The server refuses to start if importing ``PRELOAD`` prints anything or
starts a thread: such output would otherwise be missing from every command's stderr.
"""
from __future__ import annotations

import atexit
import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import threading
from typing import Any, Optional, Sequence

#: (not cv2: its import starts OpenCV's worker threads, which a fork does not carry over; it imports in 0.3 s)
PRELOAD = ("numpy", "torch", "tensordict", "torchrl", "hydra", "omegaconf", "gymnasium", "yaml", "matplotlib")
#: variables that the preloaded libraries read when they are imported: a command setting another value runs fresh
FRESH_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "CUDA_VISIBLE_DEVICES", "PYTHONHASHSEED", "PYTHONWARNINGS",
             "PYTHONDONTWRITEBYTECODE", "PYTHONSAFEPATH", "MPLBACKEND", "TORCH_LOGS", "TORCHDYNAMO_DISABLE")
_lock = threading.Lock()
_server: Optional["_Server"] = None


def _forkable(args: Sequence[Any], env: Optional[dict]) -> bool:
    if os.environ.get("TRACKING_RL_TEST_FRESH") == "1":
        return False
    args = [os.fspath(a) for a in args]
    if len(args) < 3 or args[0] != sys.executable or args[1] != "-m":
        return False
    if env is not None and any(env.get(k) != os.environ.get(k) for k in FRESH_ENV):
        return False
    return True


def run(args, *, input=None, capture_output=False, timeout=None, check=False, **kw):
    """``subprocess.run``, through the fork server when the command is ``python -m module ...``."""
    if not _forkable(args, kw.get("env")):
        return subprocess.run(args, input=input, capture_output=capture_output, timeout=timeout, check=check, **kw)
    if capture_output:
        kw["stdout"] = kw["stderr"] = subprocess.PIPE
    if input is not None:
        kw["stdin"] = subprocess.PIPE
    with Popen(args, **kw) as proc:
        try:
            out, err = proc.communicate(input, timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise
    done = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    if check:
        done.check_returncode()
    return done


def Popen(args, **kw):
    """``subprocess.Popen``, a forked child of the server when the command is ``python -m module ...``."""
    if not _forkable(args, kw.get("env")):
        return subprocess.Popen(args, **kw)
    return _Forked(args, **kw)


class _Server:
    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="apps-")
        self.path = os.path.join(self.dir, "server.sock")
        self.log = os.path.join(self.dir, "server.err")
        with open(self.log, "wb") as err:
            self.proc = subprocess.Popen([sys.executable, os.path.abspath(__file__), self.path], stdin=subprocess.DEVNULL,
                                         stdout=subprocess.PIPE, stderr=err, cwd=self.dir)
        ready = self.proc.stdout.readline()
        with open(self.log) as f:
            printed = f.read()
        if ready != b"ready\n" or printed:
            self.proc.kill()
            raise RuntimeError(f"tests/apps.py: the fork server did not start cleanly (importing {PRELOAD}):\n"
                               f"{ready.decode()}{printed}")
        atexit.register(self.close)

    def close(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait()


def _connect() -> socket.socket:
    global _server
    with _lock:
        if _server is None or _server.proc.poll() is not None:
            _server = _Server()
        path = _server.path
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.connect(path)
    return sock


def _child_end(spec, default_fd: int, mode: str, opened: list, ours: list):
    """The fd the child gets for a Popen stream argument; a pipe's other end is appended to ``ours``."""
    if spec is None:
        return default_fd
    if spec == subprocess.DEVNULL:
        fd = os.open(os.devnull, os.O_RDWR)
        opened.append(fd)
        return fd
    if spec == subprocess.PIPE:
        r, w = os.pipe()
        child, mine = (r, w) if mode == "w" else (w, r)
        opened.append(child)
        ours.append(mine)
        return child
    if isinstance(spec, int):
        return spec
    return spec.fileno()


class _Forked:
    """The part of ``subprocess.Popen`` the tests use, for a child of the fork server."""

    def __init__(self, args, *, cwd=None, env=None, stdin=None, stdout=None, stderr=None, text=False,
                 universal_newlines=None, encoding=None, errors=None, start_new_session=False, bufsize=-1):
        self.args = args
        self.returncode: Optional[int] = None
        text = bool(text or universal_newlines or encoding or errors)
        opened: list = []
        fds, mine = [], {}
        for name, spec, fd, mode in (("stdin", stdin, 0, "w"), ("stdout", stdout, 1, "r"), ("stderr", stderr, 2, "r")):
            if name == "stderr" and spec == subprocess.STDOUT:
                fds.append(fds[1])
                continue
            ours: list = []
            fds.append(_child_end(spec, fd, mode, opened, ours))
            mine[name] = ours[0] if ours else None
        request = {"argv": [os.fspath(a) for a in args[2:]], "cwd": os.path.abspath(os.fspath(cwd or os.getcwd())),
                   "env": dict(os.environ if env is None else env), "new_session": bool(start_new_session)}
        self._sock = _connect()
        socket.send_fds(self._sock, [b"F"], fds)
        self._sock.sendall(json.dumps(request).encode() + b"\n")
        for fd in opened:
            os.close(fd)
        self._buf = b""
        self.pid = int(self._readline(None))
        self.stdin = self.stdout = self.stderr = None
        for name, fd in mine.items():
            if fd is not None:
                mode = ("w" if name == "stdin" else "r") + ("" if text else "b")
                setattr(self, name, open(fd, mode, encoding=encoding if text else None,
                                         errors=errors if text else None))
        self._readers: dict = {}

    # --------------------------------------------------------------------------------------------- the exit status
    def _readline(self, timeout: Optional[float]) -> Optional[bytes]:
        while b"\n" not in self._buf:
            if not select.select([self._sock], [], [], timeout)[0]:
                return None
            chunk = self._sock.recv(64)
            if not chunk:
                raise RuntimeError("tests/apps.py: the fork server ended before reporting its child's exit")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        return line

    def _status(self, timeout: Optional[float]) -> Optional[int]:
        if self.returncode is None:
            line = self._readline(timeout)
            if line is None:
                return None
            self.returncode = int(line)
            self._sock.close()
        return self.returncode

    def poll(self) -> Optional[int]:
        return self._status(0.0)

    def wait(self, timeout: Optional[float] = None) -> int:
        code = self._status(timeout)
        if code is None:
            raise subprocess.TimeoutExpired(self.args, timeout)
        return code

    def communicate(self, input=None, timeout: Optional[float] = None):
        if self.stdin is not None and not self.stdin.closed:
            if input:
                self.stdin.write(input)
            self.stdin.close()
        for name in ("stdout", "stderr"):
            stream = getattr(self, name)
            if stream is not None and name not in self._readers:
                chunks: list = []
                reader = threading.Thread(target=lambda s=stream, c=chunks: c.append(s.read()), daemon=True)
                reader.start()
                self._readers[name] = (reader, chunks)
        for reader, _ in self._readers.values():
            reader.join(timeout)
            if reader.is_alive():
                raise subprocess.TimeoutExpired(self.args, timeout)
        self.wait(timeout)
        out = [self._readers[n][1][0] if n in self._readers else None for n in ("stdout", "stderr")]
        for name in ("stdout", "stderr"):
            stream = getattr(self, name)
            if stream is not None:
                stream.close()
        return out[0], out[1]

    # ----------------------------------------------------------------------------------------------------- signals
    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(15)

    def kill(self) -> None:
        self.send_signal(9)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for name in ("stdin", "stdout", "stderr"):
            stream = getattr(self, name)
            if stream is not None and not stream.closed:
                stream.close()
        if self.returncode is None:
            self.wait()


# ------------------------------------------------------------------------------------------------------ the server
def _serve(path: str) -> None:
    import ctypes
    import importlib
    import signal

    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: end with the test process
    if os.getppid() == 1:
        return
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    # Python threads would be lost half-way by a fork; OpenBLAS's worker (numpy) restarts after it (pthread_atfork)
    if threading.active_count() != 1:
        print(f"importing {PRELOAD} started Python threads: {threading.enumerate()}", file=sys.stderr, flush=True)
        return
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(64)
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    sys.stdout.write("ready\n")
    sys.stdout.flush()
    waiting: dict = {}
    while True:
        ready, _, _ = select.select([listener, wake_r], [], [])
        if wake_r in ready:
            os.read(wake_r, 4096)
        while waiting:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            conn = waiting.pop(pid)
            try:
                conn.sendall(f"{os.waitstatus_to_exitcode(status)}\n".encode())
            except OSError:
                pass
            conn.close()
        if listener in ready:
            conn, _ = listener.accept()
            _, fds, _, _ = socket.recv_fds(conn, 1, 3)
            with conn.makefile("rb") as f:
                request = json.loads(f.readline())
            pid = os.fork()
            if pid == 0:
                listener.close()
                for other in waiting.values():
                    other.close()
                signal.set_wakeup_fd(-1)
                os.close(wake_r)
                os.close(wake_w)
                conn.close()
                _become(request, fds)
            for fd in set(fds):
                os.close(fd)
            waiting[pid] = conn
            conn.sendall(f"{pid}\n".encode())


def _become(request: dict, fds: list) -> None:
    """In the forked child: become ``python -m module args`` and exit with its status."""
    import runpy
    import signal
    import traceback

    code = 1
    try:
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if request["new_session"]:
            os.setsid()
        for target, fd in enumerate(fds):
            os.dup2(fd, target)
        for fd in set(fds) - {0, 1, 2}:
            os.close(fd)
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        extra = [os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
        sys.path[:] = [request["cwd"], *extra, *_BASE_PATH]
        if os.environ.get("PYTHONUNBUFFERED"):
            sys.stdout.reconfigure(write_through=True)
            sys.stderr.reconfigure(write_through=True)
        module, *argv = request["argv"]
        sys.argv = [module, *argv]
        if os.environ.get("TRACKING_RL_TEST_LOKY_FORK", "1") == "1":
            import warnings

            from joblib.externals.loky.backend.context import set_start_method

            set_start_method("fork", force=True)  # joblib's workers: forks of this command, not new interpreters
            warnings.filterwarnings("ignore", message="`fork` start method should not be used with `loky`")
        try:
            runpy.run_module(module, run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as done:
            if done.code is None:
                code = 0
            elif isinstance(done.code, int):
                code = done.code
            else:
                print(done.code, file=sys.stderr)
                code = 1
        except KeyboardInterrupt:
            traceback.print_exc()
            code = -signal.SIGINT
        except BaseException:
            traceback.print_exc()
            code = 1
        threading._shutdown()
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
        if code == -signal.SIGINT:
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGINT)
    except BaseException:
        traceback.print_exc()
    finally:
        os._exit(code & 0xFF if code >= 0 else 1)


#: the server's sys.path less this file's directory and its own PYTHONPATH entries: the interpreter's own
_BASE_PATH: list = []

if __name__ == "__main__":
    _own = {os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p}
    _BASE_PATH[:] = [p for p in sys.path[1:] if os.path.abspath(p) not in _own]
    sys.path[:] = list(_BASE_PATH)  # the server imports only installed libraries, never this project
    _serve(sys.argv[1])
