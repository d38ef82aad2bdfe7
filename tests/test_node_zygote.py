"""Bring-up's nodes forked from one zygote (rrc_bringup.node_zygote) behave as `python -m`
starts them: their own environment, log, command line and session; their exit codes as
subprocess reports them (a refusal 2, SIGTERM 130, SIGKILL -9); and a normal exit is clean (the
middleware's tracing library, started in the zygote, made every forked node's exit a SIGSEGV
until its fork hooks were called)."""

import os
import signal
import subprocess
import time

import psutil
import pytest
import rclpy

from conftest import rclpy_in_test, ros_env
from rrc_bringup.bringup import Graph
from rrc_bringup.node_zygote import Zygote

pytestmark = pytest.mark.hang_guard(300, "forked torque_loop_node processes to start and exit")
EXIT_GUARD_S = 30.0
LOOP = "torque_loop_node.torque_loop_node"


def _up(log, timeout_s=60.0) -> None:
    """Wait (a hang guard) until the node's log says it is configured and waiting."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if log.exists() and "[INFO]" in log.read_text():
            return
        time.sleep(0.1)
    pytest.fail(f"hang guard: {log.name} showed no start-up line within {timeout_s:g} s")


def test_a_forked_node_is_the_process_python_m_would_be(tmp_path):
    """Its DDS domain is its own environment's, not the zygote's (started on another)."""
    node_env = ros_env()
    zygote = Zygote([LOOP], ros_env(), tmp_path / "zygote.log")
    done = rclpy_in_test(node_env)
    try:
        log = tmp_path / "torque_loop_node.log"
        proc = zygote.start(LOOP, ["--ros-args", "-p", "use_sim_time:=false"], node_env, log)
        _up(log)
        me = psutil.Process(proc.pid)
        assert me.cmdline()[1:4] == ["-m", LOOP, "--ros-args"]
        assert os.getsid(proc.pid) == proc.pid  # its own session: killpg reaches it alone
        assert me.parent().pid == zygote._proc.pid
        probe = rclpy.create_node("zygote_probe")
        deadline = time.monotonic() + 30  # a hang guard on discovery
        while "torque_loop_node" not in probe.get_node_names():
            assert time.monotonic() < deadline, "the forked node never joined its domain"
            rclpy.spin_once(probe, timeout_sec=0.1)
        probe.destroy_node()
        assert proc.poll() is None
        proc.terminate()
        assert proc.wait(timeout=EXIT_GUARD_S) == 130, log.read_text()[-2000:]  # not -11
        assert zygote.cpu_s[proc.pid] > 0
    finally:
        done()
        zygote.close()


def test_a_refusal_and_a_kill_report_their_codes(tmp_path):
    env = ros_env()
    graph = Graph(env, preload=(LOOP,), log_dir=tmp_path)
    try:
        refused = graph.start(LOOP, ["no_such_parameter:=1", "__node:=refused"], tmp_path)
        assert refused.wait(timeout=EXIT_GUARD_S) == 2
        assert "no_such_parameter" in (tmp_path / "refused.log").read_text()
        killed = graph.start(LOOP, ["use_sim_time:=false", "__node:=killed"], tmp_path)
        _up(tmp_path / "killed.log")
        killed.kill()
        assert killed.wait(timeout=EXIT_GUARD_S) == -signal.SIGKILL
        with pytest.raises(subprocess.TimeoutExpired):
            graph.start(LOOP, ["use_sim_time:=false", "__node:=alive"], tmp_path).wait(0.2)
    finally:
        graph.teardown()
    assert all(p.poll() is not None for _, p in graph.procs)


def test_a_module_that_does_not_exist_is_its_own_error(tmp_path):
    zygote = Zygote(["no_such_package.node"], ros_env(), tmp_path / "zygote.log")
    try:
        proc = zygote.start("no_such_package.node", [], ros_env(), tmp_path / "node.log")
        assert proc.wait(timeout=EXIT_GUARD_S) == 1
        assert "No module named 'no_such_package'" in (tmp_path / "node.log").read_text()
        assert "no_such_package.node did not import" in (tmp_path / "zygote.log").read_text()
    finally:
        zygote.close()
