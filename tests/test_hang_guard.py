"""The suite's hang guards (pytest.ini, conftest.hang_guard): a test that hangs fails after its
guard and the failure names what it was waiting for; the suite goes on."""

import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_a_hung_test_fails_naming_what_it_waited_for(tmp_path):
    (tmp_path / "test_hangs.py").write_text(
        "import time, pytest\n\n"
        "@pytest.mark.hang_guard(2, 'the answer that never comes')\n"
        "def test_hangs():\n    time.sleep(60)\n\n"
        "def test_after():\n    pass\n"
    )
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "-p",
            "conftest",
            "-c",
            str(TESTS.parent / "pytest.ini"),
            "--rootdir",
            str(tmp_path),
            str(tmp_path / "test_hangs.py"),
        ],
        cwd=tmp_path,
        env={"PYTHONPATH": str(TESTS), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    out = run.stdout + run.stderr
    assert run.returncode == 1, out
    assert "1 failed, 1 passed" in out, out  # the suite went on
    assert "Timeout (>2.0s) from pytest-timeout" in out, out
    assert (
        "no result within its hang guard of 2 s of wall time; it was waiting for the answer that "
        "never comes" in out
    ), out
