"""`rovlock sim`: bad input as one line and exit 2, the SDP, a snapshot, and a real run in a
subprocess seen by pymavlink and by the engine's video source through the written SDP."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")  # a MAVLink 2 ground station, whatever ran before

import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from lockctl.cli.main import main


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(
    ("argv", "reason"),
    [
        (["--object", "x!"], "unknown object"),
        (["--size", "640by480"], "WIDTHxHEIGHT"),
        (["--size", "641x480"], "even"),
        (["--fps", "0"], "fps"),
        (["--seed", "-1"], "seed"),
        (["--severity", "0"], "--severity"),
        (["--severity", "1.5"], "--severity"),
        (["--severity", "nan"], "--severity"),
        (["--mavlink", "udp://127.0.0.1:14550"], "bad MAVLink URL"),
        (["--mavlink", "tcp:127.0.0.1:5760"], "bad MAVLink URL"),
        (["--video", "rtp://127.0.0.1:5600"], "bad video URL"),
        (["--video", "udp://127.0.0.1:99999"], "bad video URL"),
        (["--param", "FS_PILOT_TIMEOUT"], "NAME=NUMBER"),
        (["--param", "NOPE=1"], "--param NOPE"),
        (["--signing-key", "/nonexistent/key"], "signing key"),
        (["--duration", "-1"], "duration"),
        (["--snapshot", "never-written.png", "--at", "-1"], "--at"),
        (["--sdp", "never-written.sdp"], "--no-video"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], reason: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim", "--no-video", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and reason in err and "Traceback" not in err, err
    assert err.startswith("rovlock sim: error: ")


def test_port_in_use_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        assert main(["sim", "--no-video", "--mavlink", f"udpin:127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "address in use" in err and str(port) in err


def test_snapshot_writes_a_png_of_the_right_size(tmp_path: Path) -> None:
    import cv2

    out = tmp_path / "start.png"
    assert main(["sim", "--snapshot", str(out), "--object", "l", "--size", "320x240"]) == 0
    img = cv2.imread(str(out))
    assert img is not None and img.shape == (240, 320, 3)
    assert img.std() > 5  # a picture, not a blank frame
    assert main(["sim", "--snapshot", str(tmp_path / "start.txt")]) == 2
    assert main(["sim", "--snapshot", str(tmp_path / "no" / "such" / "dir.png")]) == 2


def test_a_run_is_a_vehicle_and_a_camera(tmp_path: Path) -> None:
    """A real `rovlock sim` process: pymavlink sees a submarine, PyAV decodes the video through
    the SDP the command printed, SIGTERM ends it with exit 0."""
    import av

    mav_port, video_port = free_port(), free_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{mav_port}", source_system=255)
    sdp_file = tmp_path / "written.sdp"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lockctl",
            "sim",
            "--mavlink",
            f"udpout:127.0.0.1:{mav_port}",
            "--video",
            f"udp://127.0.0.1:{video_port}",
            "--size",
            "320x240",
            "--fps",
            "15",
            "--sdp",
            str(sdp_file),
            "--status-every",
            "0.5",
            "--duration",
            "20",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None and proc.stderr is not None
        printed = []
        while not printed or not printed[-1].startswith("a=framerate"):
            line = proc.stdout.readline()
            if not line:
                pytest.fail(f"rovlock sim ended before printing the SDP: {proc.stderr.read()}")
            printed.append(line)
        sdp = tmp_path / "printed.sdp"
        sdp.write_text("".join(printed))
        assert sdp_file.read_text().replace("\r\n", "\n") == sdp.read_text()
        hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=8.0)
        assert hb is not None and hb.type == mavutil.mavlink.MAV_TYPE_SUBMARINE
        sizes = []
        with av.open(
            str(sdp), format="sdp", timeout=5.0, options={"protocol_whitelist": "file,udp,rtp"}
        ) as container:
            for frame in container.decode(video=0):
                sizes.append((frame.width, frame.height))
                if len(sizes) == 5:
                    break
        assert sizes == [(320, 240)] * 5
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=5.0)
        assert time.monotonic() - t0 < 4.0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        gcs.close()
    assert proc.returncode == 0, err
    assert out == ""  # stdout held the SDP and nothing else
    assert "m=video" in sdp.read_text() and "H264/90000" in sdp.read_text()
    assert "rovlock sim: MAVLink" in err and "disarmed" in err and "Traceback" not in err
