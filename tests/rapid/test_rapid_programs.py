"""RAPID/: syntax (rapidchecker), agreement with the protocol and the jobs, and sync with jobs/."""

import dataclasses
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from cell.job import load_job
from cell.rapid import protocol as P
from cell.rapid.export import TOOL_GRIP_Z_MM, ExportError, export_job, module_names, module_paths, render_job
from rapid_helpers import JOBS, ROOT, job_with, main_job

RAPID = ROOT / "RAPID"
SOCKET = RAPID / "T_SOCKET" / "CellSocket.sys"
SHARED = RAPID / "CellShared.sys"
ARM_R, ARM_L = RAPID / "T_ROB_R" / "CellArm_R.mod", RAPID / "T_ROB_L" / "CellArm_L.mod"
MODULES = sorted(RAPID.rglob("*.mod")) + sorted(RAPID.rglob("*.sys"))


def _rapidchecker(paths, workers: int = 2):
    """(worst exit code, output) of rapidchecker over `paths`, in `workers` processes."""
    # run where rapidchecker.toml is: the checker reads it from the working directory. It wraps its
    # report at the terminal's width (80 columns without one), which split a long temporary path
    # across two lines; COLUMNS keeps every path whole
    env = {**os.environ, "COLUMNS": "10000"}
    runs = [subprocess.Popen([sys.executable, "-m", "rapidchecker", *map(str, paths[i::workers])], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
            for i in range(min(workers, len(paths)))]
    outputs = [run.communicate(timeout=120)[0] for run in runs]
    return max(run.returncode for run in runs), "".join(outputs)


def _code(text: str) -> str:
    """RAPID text without comments (a '!' outside a string starts one)."""
    return "\n".join(re.sub(r'!(?=(?:[^"]*"[^"]*")*[^"]*$).*', "", line) for line in text.splitlines())


def _constants(path) -> dict[str, str]:
    return dict(re.findall(r"CONST \w+ (\w+) := (.+?);", _code(path.read_text())))


def _numbers(text: str) -> list[float]:
    return [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:E[+-]?\d+)?", text)]


def test_every_rapid_module_passes_rapidchecker():
    assert len(MODULES) == 4 + 3 * len(JOBS)
    code, output = _rapidchecker(MODULES)
    assert code == 0, output


def test_rapidchecker_does_catch_bad_rapid_under_this_config(tmp_path):
    two_spaces = tmp_path / "two.sys"
    two_spaces.write_text(re.sub(r"^( +)", lambda m: " " * (len(m.group(1)) // 2), SOCKET.read_text(), flags=re.M))
    unclosed = tmp_path / "unclosed.sys"
    unclosed.write_text(SOCKET.read_text().replace("ENDTEST", "ENDTST"))
    code, output = _rapidchecker([two_spaces, unclosed], workers=1)
    assert code == 1
    assert "Bad indentation" in output and "unclosed.sys" in output


def test_socket_task_constants_are_the_protocols():
    c = {name: value for name, value in _constants(SOCKET).items()}
    assert {command.name: int(c[f"CMD_{command.name}"]) for command in P.Command} == {
        command.name: int(command) for command in P.Command}
    assert re.findall(r"CONST (\w+) CMD_", _code(SOCKET.read_text())) == ["dnum"] * len(P.Command)  # any code echoes
    assert [int(c[n]) for n in ("STATUS_OK", "STATUS_ALREADY_RELEASED", "STATUS_NOT_READY",
                                "STATUS_UNKNOWN_COMMAND")] == [P.STATUS_OK, P.STATUS_ALREADY_RELEASED,
                                                               P.STATUS_NOT_READY, P.STATUS_UNKNOWN_COMMAND]
    assert {int(c[f"PHASE_{p.name}"]): p.name for p in P.Phase} == {int(p): p.name for p in P.Phase}
    assert {int(c[f"STOPPED_BY_{s.name}"]): s.name for s in P.StopCause} == {int(s): s.name for s in P.StopCause}
    assert int(c["REQUEST_BYTES"]) == P.REQUEST_BYTES and int(c["UM_PER_MM"]) == P.UM_PER_MM
    assert int(c["QUATERNION_SCALE"]) == P.QUATERNION_SCALE
    assert float(c["CLOSE_WAIT_S"]) == P.SHUTDOWN_CLOSE_WAIT_S
    assert c["VIRTUAL_SERVER_ADDRESS"] == f'"{P.VIRTUAL_HOST}"'
    assert (c["TASK_RIGHT"], c["TASK_LEFT"]) == ('"T_ROB_R"', '"T_ROB_L"')


def test_the_phases_and_stop_causes_the_rapid_can_report_are_the_protocols():
    returned = set(re.findall(r"RETURN (PHASE_\w+);", _code(SOCKET.read_text())))
    assert returned == {f"PHASE_{p.name}" for p in P.Phase}
    summed = set(re.findall(r"cause := cause \+ (STOPPED_BY_\w+);", _routine(SOCKET, "StopCause")))
    assert summed == {f"STOPPED_BY_{s.name}" for s in P.StopCause}
    # the simulator reports each of them over TCP: tests/rapid/test_rapid_controller.py


def _routine(path, name: str) -> str:
    match = re.search(rf"^    (?:PROC|FUNC \w+) {name}\(.*?^    END(?:PROC|FUNC)", _code(path.read_text()), re.S | re.M)
    assert match, f"{name} not in {path.name}"
    return match.group(0)


def test_the_grippers_payload_is_packed_in_protocol_order():
    body = _routine(SOCKET, "ReplyGrippers")
    packs = re.findall(r"^\s*(ReplyHeader|PackPosition|PackNum) (.*);", body, re.M)
    assert packs == [("ReplyHeader", "CMD_GRIPPERS, StopCause(phase)"),
                     ("PackPosition", "grip_sample{ARM_RIGHT}.trans + GRIP_OFFSET_RIGHT_MM"),
                     ("PackPosition", "grip_sample{ARM_LEFT}.trans + GRIP_OFFSET_LEFT_MM"),
                     ("PackNum", "phase")]
    assert body.index("SampleGrippers;") < body.index("phase := CurrentPhase();") < body.index("ReplyHeader")
    assert re.findall(r"point_mm\.(\w)", _routine(SOCKET, "PackPosition")) == ["x", "y", "z"]
    assert "UM_PER_MM" in _routine(SOCKET, "PackPosition")
    sample = _routine(SOCKET, "SampleGrippers")
    for arm in ("RIGHT", "LEFT"):
        assert re.search(rf"grip_sample{{ARM_{arm}}} := CRobT\(\\TaskName:=TASK_{arm} \\Tool:=tool_grip "
                         rf"\\WObj:=wobj0\);", sample)
    assert "grip_sampled := TRUE;" in sample


def test_the_orientations_payload_is_packed_in_protocol_order_from_the_grippers_sample():
    body = _routine(SOCKET, "ReplyOrientations")
    packs = re.findall(r"^\s*(ReplyHeader|PackOrientation) (.*);", body, re.M)
    assert packs == [("ReplyHeader", "CMD_ORIENTATIONS, STATUS_OK"),
                     ("PackOrientation", "grip_sample{ARM_RIGHT}.rot"),
                     ("PackOrientation", "grip_sample{ARM_LEFT}.rot")]
    assert "IF NOT grip_sampled SampleGrippers;" in body  # asked before any GRIPPERS: the orientations of now
    assert re.findall(r"Round\(rotation\.(q\d) \* QUATERNION_SCALE\)", _routine(SOCKET, "PackOrientation")) == [
        "q1", "q2", "q3", "q4"]
    # a new connection's ORIENTATIONS never answers from the previous client's sample
    serve = _routine(SOCKET, "ServeSupervisor")
    assert serve.index("grip_sampled := FALSE;") < serve.index("WHILE serving DO")
    assert re.search(r"CASE CMD_ORIENTATIONS:\s+ReplyOrientations;", serve)


def test_fields_are_little_endian_dints_and_requests_exactly_four_bytes():
    code = _code(SOCKET.read_text())
    raw_calls = re.findall(r"(?:Pack|Unpack)RawBytes [^;]*;", code)
    assert len(raw_calls) == 2
    assert all("\\IntX:=DINT" in call and "\\Network" not in call for call in raw_calls)
    assert "VAR dnum command;" in _routine(SOCKET, "ReceiveCommand")
    assert "PROC PackField(dnum value)" in code and "PackField NumToDnum(value);" in _routine(SOCKET, "PackNum")
    receive = re.findall(r"SocketReceive [^;]*;", code)
    assert receive == ["SocketReceive client_socket \\RawData:=request \\ReadNoOfBytes:=REQUEST_BYTES "
                       "\\Time:=timeout_s;",
                       "SocketReceive client_socket \\RawData:=request \\ReadNoOfBytes:=REQUEST_BYTES "
                       "\\Time:=CLOSE_WAIT_S;"]
    assert "\\ClientAddress:=client_address" in code and "LINK_SUPERVISOR_ADDRESS" in code
    assert "StopMove \\Quick \\AllMotionTasks;" in _routine(SOCKET, "StopArms")
    handler = _routine(SOCKET, "ServeSupervisor").split("ERROR", 1)[1]
    assert "ERR_SOCK_CLOSED" in handler and "ERR_SOCK_TIMEOUT" in handler and "StopArmsIfMoving" in handler


def test_every_wait_of_the_socket_task_is_bounded_and_watches_the_arms():
    code = _code(SOCKET.read_text())
    # no wait without an end: accept within the watchdog, receive within the idle time or the watchdog
    assert "WAIT_MAX" not in code
    assert re.findall(r"SocketAccept [^;]*;", code) == [
        "SocketAccept server_socket, client_socket \\ClientAddress:=client_address \\Time:=LINK_WATCHDOG_S;"]
    accept = _routine(SOCKET, "AcceptSupervisor").split("ERROR", 1)[1]
    assert "ERR_SOCK_TIMEOUT" in accept and "StopArmsIfMoving STOPPED_BY_LINK" in accept
    receive = _routine(SOCKET, "ReceiveCommand")
    assert "timeout_s := LINK_IDLE_S" in receive and "IF cell_start_released timeout_s := LINK_WATCHDOG_S" in receive
    # the task's start stops arms it finds released; the loop watches the arms between waits
    assert "StopArmsIfMoving STOPPED_BY_LINK" in _routine(SOCKET, "StartWatching")
    main = _routine(SOCKET, "main")
    assert main.index("StartWatching") < main.index("WHILE TRUE") < main.index("WatchArms")
    assert "WatchArms;" in _routine(SOCKET, "ServeSupervisor")
    # the listener stays open: only a socket error closes it; SHUTDOWN and a lost client close the client
    assert "CloseListener" not in _routine(SOCKET, "ServeSupervisor")
    shutdown = _routine(SOCKET, "ServeSupervisor").split("CASE CMD_SHUTDOWN:", 1)[1].split("DEFAULT:", 1)[0]
    assert shutdown.index("SendReply") < shutdown.index("AwaitClientClose")


def test_the_socket_task_binds_where_the_controller_is_and_resumes_motion():
    address = _routine(SOCKET, "ServerAddress")
    assert "IF NOT RobOS() RETURN VIRTUAL_SERVER_ADDRESS;" in address
    assert 'IF LINK_SERVER_ADDRESS = "" RETURN GetSysInfo(\\LanIp);' in address
    assert "SocketBind server_socket, address, LINK_PORT;" in _routine(SOCKET, "OpenListener")
    resume = _routine(SOCKET, "ResumeMotionIfCleared")
    assert "IF cell_motion_halted AND NOT cell_stop_request THEN" in resume
    assert "StartMove \\AllMotionTasks;" in resume
    assert "cell_motion_halted := TRUE;" in _routine(SOCKET, "StopArms")


def test_every_stop_refusal_and_socket_error_reaches_the_event_log():
    for routine, header in (("AcceptSupervisor", '"Cell link: client refused"'),
                            ("OpenListener", '"Cell link: cannot listen"'),
                            ("StopArms", '"Cell link: arms stopped"')):
        assert "ErrWrite " in _routine(SOCKET, routine) and header in _routine(SOCKET, routine), routine
    # every stop goes through StopArms, which writes it
    assert len(re.findall(r"StopMove \\Quick \\AllMotionTasks", _code(SOCKET.read_text()))) == 1
    for arm in (ARM_R, ARM_L):
        handler = _routine(arm, "main").split("ERROR", 1)[1]
        assert 'ErrWrite "Cell arm fault"' in handler and "cell_arm_fault{ARM_NO} := TRUE;" in handler
        assert "cell_stop_request := TRUE;" in handler and "EndForGood;" in handler


def test_the_arms_leave_synchronised_mode_and_tell_they_execute():
    for arm in (ARM_R, ARM_L):
        assert re.search(r"UNDO\s+SyncMoveUndo;", _routine(arm, "RunPath"))
        assert "SyncMoveUndo;" in _routine(arm, "EndForGood") and "EXIT;" in _routine(arm, "EndForGood")
        reset = _routine(arm, "ResetArm")
        assert "ITimer ALIVE_PERIOD_S, alive_interrupt;" in reset and "StartMove;" in reset
        assert "cell_arm_fault{ARM_NO} := FALSE;" in reset
        code = _code(arm.read_text())
        assert re.search(r"TRAP TellAlive\s+cell_arm_alive\{ARM_NO\} := TRUE;\s+ENDTRAP", code)
        assert "ConfJ \\Off;" in code and "ConfL \\Off;" in code


def test_shared_pers_data_is_declared_once():
    declared = {}
    for path in RAPID.rglob("*"):
        if path.suffix in (".mod", ".sys"):
            for name in re.findall(r"^\s*PERS \w+ (cell_\w+)", _code(path.read_text()), re.M):
                declared.setdefault(name, []).append(path.relative_to(RAPID).as_posix())
    assert declared and all(places == ["CellShared.sys"] for places in declared.values()), declared


def test_the_two_arm_main_modules_mirror_each_other():
    swaps = [("CellArm_R", "CellArm_L"), ("Right arm", "Left arm"), ("T_ROB_R", "T_ROB_L"),
             ("<job>_R.mod", "<job>_L.mod"), ("with the left arm", "with the right arm"), ("ARM_RIGHT", "ARM_LEFT")]
    mirrored = ARM_R.read_text()
    for right, left in swaps:
        mirrored = mirrored.replace(right, left)
    assert mirrored == ARM_L.read_text()


def test_sys_cfg_declares_the_three_tasks_and_loads_shipped_modules():
    cfg = (RAPID / "SYS.cfg").read_text()
    assert set(re.findall(r'-Name "(T_\w+)"', cfg)) == {"T_ROB_L", "T_ROB_R", "T_SOCKET"}
    assert re.search(r'-Name "T_SOCKET" -Type "SEMISTATIC"', cfg)
    for task in ("T_ROB_L", "T_ROB_R"):
        assert re.search(rf'-Name "{task}" -Type "NORMAL" -MotionTask', cfg)
    for file, module in re.findall(r'-File "HOME:/cell/([\w/.]+)" -ModName "(\w+)"', cfg):
        assert (RAPID / file).is_file(), file
        assert re.match(rf"MODULE {module}\b", (RAPID / file).read_text())


@pytest.mark.parametrize("path", JOBS, ids=lambda p: p.stem)
def test_data_modules_carry_the_job(path):
    job = load_job(path)
    paths = module_paths(job.name, RAPID)
    link = _constants(paths["T_SOCKET"])
    assert int(link["LINK_PORT"]) == job.robot.port == P.DEFAULT_PORT
    assert job.robot.controller == "virtual"  # the simulated cell: loopback, as a virtual controller
    assert link["LINK_SERVER_ADDRESS"] == '""'  # RobOS() picks loopback on a virtual controller
    assert float(link["LINK_IDLE_S"]) == job.robot.idle_timeout_s
    assert link["LINK_SUPERVISOR_ADDRESS"] == f'"{job.robot.supervisor_address}"'
    assert float(link["LINK_WATCHDOG_S"]) == job.robot.watchdog_s
    assert _numbers(link["GRIP_OFFSET_RIGHT_MM"]) == list(job.grip_offsets.right_mm)
    assert _numbers(link["GRIP_OFFSET_LEFT_MM"]) == list(job.grip_offsets.left_mm)
    tools = set()
    for task, arm in (("T_ROB_R", "right"), ("T_ROB_L", "left"), ("T_SOCKET", None)):
        text = _code(paths[task].read_text())
        tools |= set(re.findall(r"TASK PERS tooldata tool_grip := (.*);", text))
        if arm is None:
            continue
        c = _constants(paths[task])
        assert c["JOB_LINEAR"] == ("TRUE" if job.motion.instruction == "MoveL" else "FALSE")
        assert _numbers(c["v_job"])[:2] == [job.motion.speed_mm_s, job.motion.orientation_speed_deg_s]
        assert _numbers(c["z_job"])[0] == job.motion.zone_mm
        targets = re.search(r"robtarget job_path\{(\d+)\} := \[(.*)\];", text, re.S)
        waypoints = getattr(job.path, arm)
        assert int(targets.group(1)) == len(waypoints)
        rows = re.findall(r"\[\[([^\]]*)\], \[([^\]]*)\]", targets.group(2))
        assert len(rows) == len(waypoints)
        for (position, quaternion), wp in zip(rows, waypoints):
            assert _numbers(position) == pytest.approx(wp.position_mm, abs=1e-9)
            q = np.array(wp.orientation_q) / np.linalg.norm(wp.orientation_q)
            assert _numbers(quaternion) == pytest.approx(q, abs=1e-6)
    assert len(tools) == 1  # the socket task's tool_grip is the arms'
    translation = re.match(r"\[TRUE, \[\[([^\]]*)\]", tools.pop()).group(1)
    assert _numbers(translation) == [0, 0, TOOL_GRIP_Z_MM] == [0, 0, 130]


def test_rapid_data_modules_are_in_sync_with_jobs(tmp_path):
    for path in JOBS:
        export_job(load_job(path), tmp_path)
    fresh = {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    shipped = {p.relative_to(RAPID): p.read_bytes() for p in RAPID.glob("T_*/jobs/*") if p.is_file()}
    assert sorted(fresh) == sorted(shipped), "run: cell rapid export jobs/*.yaml RAPID"
    stale = [str(name) for name in fresh if fresh[name] != shipped[name]]
    assert not stale, f"out of date, run `cell rapid export jobs/*.yaml RAPID`: {stale}"


def test_export_follows_a_changed_job_and_refuses_bad_names():
    job = job_with(motion={"instruction": "MoveL", "speed_mm_s": 55.5, "zone_mm": 0.0},
                   robot={"address": "10.1.2.3:2020", "watchdog_s": 0.5, "controller": "real",
                          "supervisor_address": "10.1.2.50", "idle_timeout_s": 12.5})
    texts = render_job(job)
    assert "CONST bool JOB_LINEAR := TRUE;" in texts["T_ROB_R"]
    assert "CONST speeddata v_job := [55.5, 10, 5000, 1000];" in texts["T_ROB_L"]
    assert "CONST zonedata z_job := [TRUE, 0, 0, 0, 0, 0, 0];" in texts["T_ROB_R"]
    assert 'LINK_SERVER_ADDRESS := "10.1.2.3";' in texts["T_SOCKET"] and "LINK_PORT := 2020;" in texts["T_SOCKET"]
    assert 'LINK_SUPERVISOR_ADDRESS := "10.1.2.50";' in texts["T_SOCKET"]
    assert "LINK_WATCHDOG_S := 0.5;" in texts["T_SOCKET"] and "LINK_IDLE_S := 12.5;" in texts["T_SOCKET"]
    # a real controller with robot.address sim: it listens on its LAN address
    lan = render_job(job_with(job, robot={"address": "sim"}))["T_SOCKET"]
    assert 'LINK_SERVER_ADDRESS := "";' in lan and "LINK_PORT := 1025;" in lan
    assert module_names("quadratic_dlo8") == {"T_ROB_R": "quadratic_dlo8_R", "T_ROB_L": "quadratic_dlo8_L",
                                               "T_SOCKET": "quadratic_dlo8_link"}
    for bad in ("8ball", "has-dash", "x" * 30):
        with pytest.raises(ExportError, match="cannot name a RAPID module"):
            module_names(bad)
    assert main_job().name in render_job(main_job())["T_ROB_R"]


@pytest.mark.parametrize("robot, words", [
    ({"controller": None}, ("robot.controller is not set", "robot.controller: virtual", "robot.controller: real")),
    ({"controller": "real"}, ("robot.controller is real but robot.supervisor_address is 127.0.0.1",
                              "would close every connection", "or ask for robot.controller: virtual")),
    ({"controller": "real", "supervisor_address": "localhost"}, ("supervisor_address is localhost",)),
    ({"controller": "virtual", "supervisor_address": "192.168.125.2"},
     ("virtual, which listens on 127.0.0.1 only", "set it to 127.0.0.1")),
])
def test_export_refuses_addresses_that_could_never_serve_the_supervisor(robot, words):
    with pytest.raises(ExportError) as info:
        render_job(job_with(robot=robot))
    assert all(w in str(info.value) for w in words), str(info.value)


def test_export_refuses_a_one_waypoint_path():
    job = main_job()
    one = dataclasses.replace(job, path=dataclasses.replace(job.path, right=job.path.right[:1], left=job.path.left[:1]))
    with pytest.raises(ExportError, match=r"path.right has 1 waypoint\(s\): the arm programs need the start pose"):
        render_job(one)
