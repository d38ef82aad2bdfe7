"""The graph's node processes forked from one process that has imported what they share.

Each node of a graph is its own process, as `ros2 run` starts it, but importing rclpy, numpy,
Pinocchio and the messages costs every process 0.5-0.9 s of CPU on this 2-core host. Bring-up
starts this process once per graph (`python -m rrc_bringup.node_zygote MODULE...` imports the
node modules; nothing is initialised: no rclpy context, participant or middleware thread
exists here) and asks it for each node: it forks, and the child becomes that node as
`python -m MODULE ARGS` would (`sys.exit(MODULE.main())`, as a console script), in its own
environment and session, its output to its log, its command line shown by ps. Not the same:
/proc/PID/environ (the kernel's copy of the start-up environment) is the zygote's; the node's
own (os.environ, getenv) is its. The stdlib's forkserver forks multiprocessing.Process objects,
whose children re-import the parent's `__main__`; a node needs a plain `-m` start.

Protocol, one JSON object a line: bring-up writes {"module", "argv", "env", "log"} on stdin; this
process answers {"pid": PID} (or {"error": TEXT}) for each, and {"exit": PID, "code": CODE,
"cpu_s": CPU} when a child ends (CODE as subprocess's returncode: negative for a signal; CPU its
user + system time, s). It ends when its stdin closes, leaving running children to bring-up's
teardown (each is a session of its own).
"""

from __future__ import annotations

import ctypes
import importlib
import json
import os
import selectors
import signal
import subprocess
import sys
import threading
import traceback
from pathlib import Path

import setproctitle

# the longest wait (wall s) for the zygote's answer to a fork request, its imports included (a
# hang guard: the imports take 1-3 s on this 2-core host, 2-5x that under load)
ANSWER_GUARD_S = 120.0


class ForkedProcess:
    """A node forked by the zygote, as much of subprocess.Popen as bring-up and the tests use:
    pid, returncode, poll(), wait(timeout), send_signal(), terminate(), kill()."""

    def __init__(self, zygote: Zygote, pid: int):
        self._zygote, self.pid, self.returncode = zygote, pid, None

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = self._zygote.exit_code(self.pid)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self._zygote.wait_exit(self.pid, timeout) is None:
            raise subprocess.TimeoutExpired(f"node process {self.pid}", timeout)
        return self.poll()

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class Zygote:
    """Bring-up's side: `python -m rrc_bringup.node_zygote` started in `env` with `preload`
    imported (its own errors in `log`); `start()` forks one node from it."""

    def __init__(self, preload: list[str], env: dict, log: Path):
        self._log = open(log, "w")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "rrc_bringup.node_zygote", *preload],
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._log,
            start_new_session=True,
        )
        self._changed = threading.Condition()
        self._answers: list[dict] = []
        self._exits: dict[int, int] = {}
        self.cpu_s: dict[int, float] = {}  # each ended child's CPU time (user + system, s)
        self._reader = threading.Thread(target=self._read, name="zygote-reader", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self._proc.stdout:
            message = json.loads(line)
            with self._changed:
                if "exit" in message:
                    self._exits[message["exit"]] = message["code"]
                    self.cpu_s[message["exit"]] = message["cpu_s"]
                else:
                    self._answers.append(message)
                self._changed.notify_all()
        with self._changed:  # the zygote is gone: no answer or exit will come
            self._answers.append({"error": f"node zygote exited ({self._proc.wait()})"})
            self._changed.notify_all()

    def start(self, module: str, argv: list[str], env: dict, log: Path) -> ForkedProcess:
        request = {"module": module, "argv": argv, "env": env, "log": str(log)}
        with self._changed:
            self._proc.stdin.write((json.dumps(request) + "\n").encode())
            self._proc.stdin.flush()
            if not self._changed.wait_for(lambda: self._answers, ANSWER_GUARD_S):
                raise RuntimeError(
                    f"hang guard: the node zygote did not fork {module} within "
                    f"{ANSWER_GUARD_S:g} s (log: {self._log.name})"
                )
            answer = self._answers.pop(0)
        if "pid" not in answer:
            raise RuntimeError(f"the node zygote could not start {module}: {answer['error']}")
        return ForkedProcess(self, answer["pid"])

    def exit_code(self, pid: int) -> int | None:
        with self._changed:
            code = self._exits.get(pid)
        if code is None and self._proc.poll() is not None:  # the zygote died: ask the kernel
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return 255  # ended, its code unknown (as multiprocessing's forkserver says)
        return code

    def wait_exit(self, pid: int, timeout: float | None) -> int | None:
        with self._changed:
            self._changed.wait_for(lambda: pid in self._exits, timeout)
            return self._exits.get(pid)

    def close(self) -> None:
        """End the zygote (its children are ended by bring-up's teardown first)."""
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._reader.join(timeout=5)
        self._log.close()


def _become(request: dict, closing: list[int]) -> None:
    """In the child: become the node `python -m module argv...` (never returns)."""
    try:
        signal.set_wakeup_fd(-1)
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        for fd in closing:
            os.close(fd)
        os.setsid()
        log = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(null)
        os.close(log)
        os.environ.clear()
        os.environ.update(request["env"])
        sys.argv = [request["module"], *request["argv"]]
        _show_as([sys.executable, "-m", *sys.argv])
        try:  # as `ros2 run` runs a console script: sys.exit(main())
            code = importlib.import_module(request["module"]).main()
        except SystemExit as exc:
            code = exc.code
    except BaseException:
        traceback.print_exc()
        code = 1
    sys.exit(code)


# glibc's program name, which rcutils names a node's log file after (~/.ros/log/NAME_PID_...)
_PROGRAM_NAME = ctypes.create_string_buffer(os.path.basename(sys.executable).encode())


def _show_as(command: list[str]) -> None:
    """ps, top and py-spy show the command line a `python -m` start would have. setproctitle
    rewrites argv[0]'s memory, glibc's program_invocation_name with it: that is set back to the
    interpreter's name, so the node's log file is named as it is without the zygote."""
    setproctitle.setproctitle(" ".join(command))
    libc = ctypes.CDLL(None)
    for name in ("program_invocation_name", "program_invocation_short_name"):
        ctypes.c_void_p.in_dll(libc, name).value = ctypes.addressof(_PROGRAM_NAME)


def _fork_safe_tracing() -> None:
    """The ROS 2 wheels' rcl links LTTng-UST (ros2_tracing), whose constructor starts two
    listener threads: a forked child has none, and LTTng's destructor then cancels threads that
    do not exist (SIGSEGV at the child's exit). LTTng's own answer is liblttng-ust-fork.so, a
    fork() that calls its before/after hooks; the wheels do not ship it, so the same hooks are
    registered here (lttng-ust 2.12's ust_before_fork/ust_after_fork_{parent,child})."""
    with open("/proc/self/maps") as maps:
        loaded = {ln.split()[-1] for ln in maps if "/liblttng-ust-" in ln}
    for path in sorted(p for p in loaded if "tracepoint" not in p and p.endswith(".so.0.0.0")):
        lib = ctypes.CDLL(path)
        sigset = ctypes.create_string_buffer(128)  # a sigset_t, kept from before to after
        os.register_at_fork(
            before=lambda lib=lib, s=sigset: lib.ust_before_fork(s),
            after_in_parent=lambda lib=lib, s=sigset: lib.ust_after_fork_parent(s),
            after_in_child=lambda lib=lib, s=sigset: lib.ust_after_fork_child(s),
        )


def _write(fd: int, message: dict) -> None:
    os.write(fd, (json.dumps(message) + "\n").encode())


def serve(preload: list[str]) -> int:
    """Import `preload`, then fork a node for each request on stdin until it closes."""
    # setproctitle takes over the command line's memory on its first call: here, while the
    # environment is the one the interpreter started with (a child replaces it)
    setproctitle.setproctitle(setproctitle.getproctitle())
    for module in preload:
        try:
            __import__(module)
        except Exception as exc:  # the node's own start reports it, with its traceback
            print(f"node_zygote: {module} did not import: {exc!r}", file=sys.stderr)
    _fork_safe_tracing()
    sig_r, sig_w = os.pipe()
    os.set_blocking(sig_r, False)
    os.set_blocking(sig_w, False)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    signal.set_wakeup_fd(sig_w)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # bring-up ends the nodes; a ^C reaches it
    stdin, stdout = sys.stdin.fileno(), sys.stdout.fileno()
    selector = selectors.DefaultSelector()
    selector.register(stdin, selectors.EVENT_READ)
    selector.register(sig_r, selectors.EVENT_READ)
    pending = b""
    while True:
        for key, _ in selector.select():
            if key.fd == sig_r:
                os.read(sig_r, 4096)
                continue
            chunk = os.read(stdin, 65536)
            if not chunk:
                return 0  # bring-up is gone: its teardown (or their own end) ends the nodes
            pending += chunk
            while b"\n" in pending:
                line, pending = pending.split(b"\n", 1)
                request = json.loads(line)
                try:
                    pid = os.fork()
                except OSError as exc:
                    _write(stdout, {"error": f"fork: {exc}"})
                    continue
                if pid == 0:
                    selector.close()
                    _become(request, [sig_r, sig_w])
                _write(stdout, {"pid": pid})
        while True:
            try:
                pid, status, usage = os.wait4(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            code, cpu_s = os.waitstatus_to_exitcode(status), usage.ru_utime + usage.ru_stime
            _write(stdout, {"exit": pid, "code": code, "cpu_s": cpu_s})


if __name__ == "__main__":
    sys.exit(serve(sys.argv[1:]))
