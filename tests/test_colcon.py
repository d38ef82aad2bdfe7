"""ros_ws builds with colcon, and each node's executable is found the way `ros2 run` finds it
(ament index prefix + lib/<pkg>/<exe>) and starts."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.hang_guard(
    600, "colcon build of ros_ws and the installed executables to start"
)

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = {
    "arm_sim_node": "arm_sim_node",
    "torque_loop_node": "torque_loop_node",
    "ct_controller_node": "ct_controller_node",
    "trajectory_node": "trajectory_node",
    "metrics_node": "metrics_node",
}


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    assert colcon, "colcon is installed by requirements.txt"
    base = tmp_path_factory.mktemp("colcon")
    run = subprocess.run(
        [
            colcon,
            "--log-base",
            str(base / "log"),
            "build",
            "--symlink-install",
            "--build-base",
            str(base / "build"),
            "--install-base",
            str(base / "install"),
        ],
        cwd=ROOT / "ros_ws",
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    packages = sorted(x.parent.name for x in (ROOT / "ros_ws" / "src").glob("*/package.xml"))
    assert f"{len(packages)} packages finished" in run.stdout and len(packages) >= 9, (
        packages,
        run.stdout,
    )
    return base / "install"


def _ros2_run_path(install: Path, pkg: str, exe: str) -> Path:
    """What `ros2 run pkg exe` resolves: the package's prefix from the ament index, then
    lib/<pkg>/<exe>."""
    env_prefix = os.pathsep.join(str(p) for p in sorted(install.iterdir()) if p.is_dir())
    old = os.environ.get("AMENT_PREFIX_PATH")
    os.environ["AMENT_PREFIX_PATH"] = env_prefix
    try:
        from ament_index_python.packages import get_package_prefix

        prefix = Path(get_package_prefix(pkg))
    finally:
        if old is None:
            os.environ.pop("AMENT_PREFIX_PATH")
        else:
            os.environ["AMENT_PREFIX_PATH"] = old
    return prefix / "lib" / pkg / exe


@pytest.mark.parametrize("pkg", list(EXECUTABLES))
def test_executable_found_like_ros2_run_and_starts(install, pkg):
    exe = _ros2_run_path(install, pkg, EXECUTABLES[pkg])
    assert exe.is_file() and os.access(exe, os.X_OK), exe
    from conftest import ros_env

    env = ros_env()
    proc = subprocess.Popen(
        [str(exe), "--ros-args", "-p", "use_sim_time:=false"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        time.sleep(4.0)
        assert proc.poll() is None, proc.stdout.read()  # up and waiting for its inputs
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_launch_files_layout_and_parameter_files_are_installed(install):
    """ros2 launch finds a package's launch files in share/<pkg>/launch (issue 13)."""
    from rrc_bringup.launch_files import generated

    share = install / "rrc_bringup" / "share" / "rrc_bringup"
    for path in generated():
        installed = share / path.parent.relative_to(ROOT / "src" / "rrc_bringup") / path.name
        assert installed.is_file() and installed.read_text() == path.read_text(), installed
    assert (share / "foxglove" / "rrcsim.json").is_file() and (
        share / "rviz" / "rrcsim.rviz"
    ).is_file()
