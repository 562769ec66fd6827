"""`cell robot-sim` and `cell rapid export` as a user runs them."""

import os
import re
import signal
import subprocess
import sys

import pytest

from cell.rapid.cli import rapid_export_main, robot_sim_main
from cell.rapid.client import RobotClient
from cell.rapid.protocol import Phase
from rapid_helpers import MAIN_JOB, ROOT


def _robot_sim(*args, preexec_fn=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    process = subprocess.Popen([sys.executable, "-m", "cell.rapid.cli", "robot-sim", str(MAIN_JOB), *args],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT,
                               preexec_fn=preexec_fn)
    banner = process.stdout.readline()
    lines = [banner]
    while not re.search(r"at (127\.0\.0\.1):(\d+)", banner):
        banner = process.stdout.readline()
        lines.append(banner)
        assert banner, "".join(lines)
    host, port = re.search(r"at (127\.0\.0\.1):(\d+)", banner).groups()
    return process, (host, int(port))


def test_robot_sim_serves_a_job_and_ends_on_shutdown():
    process, address = _robot_sim("--port", "0")
    try:
        client = RobotClient(*address, connect_timeout_s=5.0, reply_timeout_s=2.0)
        client.connect()
        assert client.start() == 0
        assert client.grippers().phase == Phase.MOVING
        client.shutdown()
        output, _ = process.communicate(timeout=10)
    finally:
        process.kill()
    assert process.returncode == 0
    for expected in ("supervisor 127.0.0.1", "START: motion released", "SHUTDOWN", "phase STOPPED"):
        assert expected in output, output


def _ignore_sigint():
    """What a non-interactive shell does to a job it starts in the background (`cell robot-sim ... &`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("sig, started", [(signal.SIGINT, None), (signal.SIGTERM, None),
                                          (signal.SIGINT, _ignore_sigint)],
                         ids=["ctrl-c", "sigterm", "ctrl-c-as-a-background-job"])
def test_robot_sim_stops_on_a_stop_signal(sig, started):
    process, _ = _robot_sim("--port", "0", preexec_fn=started)
    try:
        process.send_signal(sig)
        output, _ = process.communicate(timeout=10)
    finally:
        process.kill()
    assert process.returncode == 130
    assert f"interrupted ({sig.name})" in output


def test_robot_sim_names_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(MAIN_JOB.read_text().replace("speed_mm_s: 20.0", "speed_mm_s: -1"))
    assert robot_sim_main([str(bad)]) == 2
    assert "motion.speed_mm_s" in capsys.readouterr().err
    assert robot_sim_main(["--no-such-flag"]) == 2


def test_rapid_export_writes_the_modules(tmp_path, capsys):
    assert rapid_export_main([str(MAIN_JOB), str(tmp_path)]) == 0
    written = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file())
    assert written == ["T_ROB_L/jobs/quadratic_dlo8_L.mod", "T_ROB_R/jobs/quadratic_dlo8_R.mod",
                       "T_SOCKET/jobs/quadratic_dlo8_link.sys"]
    assert capsys.readouterr().out.count("quadratic_dlo8") == 3
    for path in written:
        assert (tmp_path / path).read_bytes() == (ROOT / "RAPID" / path).read_bytes()
    assert rapid_export_main([str(tmp_path / "missing.yaml"), str(tmp_path)]) == 2


def test_rapid_export_refuses_a_real_controller_serving_only_loopback(tmp_path, capsys):
    real = tmp_path / "real.yaml"
    real.write_text(MAIN_JOB.read_text().replace("  controller: virtual", "  controller: real"))
    assert rapid_export_main([str(real), str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cell rapid export: job quadratic_dlo8: robot.controller is real but "
                          "robot.supervisor_address is 127.0.0.1"), err
    assert "robot.controller: virtual" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing half written
