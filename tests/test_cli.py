"""The `hw2` command line: dispatcher, help, `--json`, `hw2 data`, `hw2 lines`."""

import json
import subprocess
import sys

import pytest

from hw2lib.cli import COMMANDS, main
from hw2lib.lidar import ROOM_SIZE, course_scan_paths


def hw2(*args):
    return subprocess.run([sys.executable, "-m", "hw2lib.cli", *args], capture_output=True, text=True)


def test_help_lists_every_command():
    out = hw2("--help").stdout
    for name in COMMANDS:
        assert name in out


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_has_help_and_json(name):
    result = hw2(name, "--help")
    assert result.returncode == 0, result.stderr
    assert "--json" in result.stdout


def test_lines_json_defaults_to_the_committed_scans(capsys):
    assert main(["lines", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["file"] for s in out["scans"]] == [str(p) for p in course_scan_paths()]
    for scan in out["scans"]:
        assert set(scan) == {"file", "n_points", "n_invalid", "n_lines", "segments", "alpha", "r", "seconds"}
        assert scan["n_lines"] == len(scan["segments"]) == len(scan["alpha"]) == len(scan["r"]) > 5
        # Room coordinates: every end point inside the 10 m room (within noise).
        for x1, y1, x2, y2 in scan["segments"]:
            assert all(-0.05 <= v <= ROOM_SIZE + 0.05 for v in (x1, y1, x2, y2))


def test_lines_flags_change_the_result(capsys):
    main(["lines", "--json", str(course_scan_paths()[0])])
    default = json.loads(capsys.readouterr().out)["scans"][0]["n_lines"]
    main(["lines", "--json", "--threshold", "0.2", "--min-length", "1.0", str(course_scan_paths()[0])])
    coarse = json.loads(capsys.readouterr().out)["scans"][0]["n_lines"]
    assert coarse < default


def test_lines_plot(tmp_path, capsys):
    out = tmp_path / "lines.png"
    assert main(["lines", "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("content,message", [
    (None, "no such scan file"),
    ("", "is empty"),
    ("1,2\n0,x\n", "line 2: 'x' is not a number"),
])
def test_lines_bad_input_is_one_clear_line(tmp_path, content, message):
    path = tmp_path / "scan.csv"
    if content is not None:
        path.write_text(content)
    result = hw2("lines", str(path))
    assert result.returncode == 2
    assert message in result.stderr and str(path) in result.stderr
    assert "Traceback" not in result.stderr


def test_lines_reports_invalid_returns(tmp_path, capsys):
    path = tmp_path / "holes.csv"
    rows = ["0.5,0.5"] + [f"{i * 0.01},{'nan' if i % 10 == 0 else 2.0}" for i in range(50)]
    path.write_text("\n".join(rows))
    main(["lines", "--json", str(path)])
    scan = json.loads(capsys.readouterr().out)["scans"][0]
    assert scan["n_points"] == 50 and scan["n_invalid"] == 5


def test_bad_parameter_is_an_error():
    result = hw2("lines", "--min-points", "1")
    assert result.returncode == 2 and "MIN_POINTS_PER_SEGMENT" in result.stderr


def test_data_scans_regenerates_the_committed_bytes():
    before = [p.read_bytes() for p in course_scan_paths()]
    result = hw2("data", "scans", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["targets"]["scans"]["files"] == 3
    assert [p.read_bytes() for p in course_scan_paths()] == before
