"""Every node ends on SIGTERM, whenever it comes (ros_main.shutdown_on_signals): before rclpy
is up, while the node is being built and configured, and while it spins."""

import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ros_env

EXIT_GUARD_S = 30.0
pytestmark = pytest.mark.hang_guard(300, "torque_loop_node processes to exit after SIGTERM")


def _wait_exit(proc: subprocess.Popen, what: str) -> int:
    try:
        return proc.wait(timeout=EXIT_GUARD_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"hang guard: {what} was still running {EXIT_GUARD_S:g} s after SIGTERM")


def _blocked_signals(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1], 16) for line in f if line.startswith("SigBlk:"))


def test_a_spinning_node_exits_on_sigterm_and_its_threads_leave_the_signal_to_sigwait():
    env = ros_env()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "torque_loop_node.torque_loop_node",
            "--ros-args",
            "-p",
            "use_sim_time:=false",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    line = ""
    deadline = time.monotonic() + 120
    while "active" not in line and time.monotonic() < deadline:  # hang guard for its start-up
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
    assert "active" in line, f"torque_loop_node did not come up: {line!r}"
    # SIGTERM (15) is blocked in the main thread: only the sigwait thread takes it
    assert _blocked_signals(proc.pid) & (1 << (signal.SIGTERM - 1))
    os.kill(proc.pid, signal.SIGTERM)
    assert _wait_exit(proc, "a spinning torque_loop_node") == 130


@pytest.mark.parametrize("delay_s", [0.05, 0.8, 1.6, 2.4])
def test_a_node_exits_on_sigterm_at_any_moment_of_its_start(delay_s):
    """0.05 s: Python is still starting (the default action ends it, -15); later ones land in
    rclpy.init, the node's construction or its configuration: exit 130, never a traceback."""
    env = ros_env()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "torque_loop_node.torque_loop_node",
            "--ros-args",
            "-p",
            "use_sim_time:=false",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    time.sleep(delay_s)
    proc.send_signal(signal.SIGTERM)
    code = _wait_exit(proc, f"torque_loop_node signalled {delay_s} s after its start")
    out = proc.stdout.read()
    assert code in (130, -signal.SIGTERM), (code, out[-2000:])
    assert "Traceback" not in out, out[-2000:]
