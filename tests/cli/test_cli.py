"""The `hw2` command line: dispatcher, help, `--json`, `hw2 data`, `hw2 lines`."""

import json
import subprocess
import sys

import pytest

from hw2lib.cli import COMMANDS, main
from hw2lib.lines.scans import course_scan_paths
from hw2lib.room import ROOM_SIZE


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
        assert set(scan) == {"file", "n_points", "n_invalid", "n_lines", "quality", "segments", "alpha", "r", "seconds"}
        assert scan["quality"]["on_boundary"] == 1.0 and scan["quality"]["n_bridging"] == 0, scan["quality"]
        assert scan["n_lines"] == len(scan["segments"]) == len(scan["alpha"]) == len(scan["r"]) > 5
        # Room coordinates: every end point inside the 10 m room (within noise).
        for x1, y1, x2, y2 in scan["segments"]:
            assert all(-0.05 <= v <= ROOM_SIZE + 0.05 for v in (x1, y1, x2, y2))


def test_lines_reads_a_carmen_log_and_a_bag(capsys, tmp_path):
    from hw2lib.paths import REAL_LIDAR_DIR

    log = REAL_LIDAR_DIR / "orebro-corrected.log.gz"
    if not log.exists():
        pytest.skip(f"real lidar logs not on this machine ({log})")
    assert main(["lines", "--json", "--carmen", str(log), "--every", "50", "--plot", str(tmp_path / "r.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["real"] and len(out["scans"]) == 5 and (tmp_path / "r.png").stat().st_size > 10_000
    assert 0 < out["summary"]["median_returns_on_segments"] <= 1
    assert main(["lines", "--carmen", str(tmp_path / "none.log")]) == 2
    assert "no such CARMEN log" in capsys.readouterr().err
    assert main(["lines", "--bag", str(tmp_path / "nobag")]) == 2
    assert "no such bag" in capsys.readouterr().err


def _n_lines(capsys, *flags, scan=0):
    assert main(["lines", "--json", *flags, str(course_scan_paths()[scan])]) == 0
    return json.loads(capsys.readouterr().out)["scans"][0]["n_lines"]


def test_each_flag_reaches_the_algorithm(capsys):
    default = _n_lines(capsys)
    assert _n_lines(capsys, "--threshold", "0.2") < default
    assert _n_lines(capsys, "--min-length", "1.0") < default
    assert _n_lines(capsys, "--min-points", "30") < default
    assert _n_lines(capsys, "--max-p2p", "0.05") != default
    assert _n_lines(capsys, "--adaptive-lambda", "45") != default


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
    result = hw2("lines", "--adaptive-lambda", "95")
    assert result.returncode == 2 and "in degrees in (0, 90), got 95" in result.stderr


@pytest.mark.parametrize("rows,n_invalid", [(["1,1", "0,2.0"], 0), (["1,1", "0,nan", "0.1,nan", "0.2,inf"], 3)])
def test_scans_too_small_for_a_line_give_zero_lines(tmp_path, capsys, rows, n_invalid):
    path = tmp_path / "small.csv"
    path.write_text("\n".join(rows))
    assert main(["lines", "--json", str(path)]) == 0
    scan = json.loads(capsys.readouterr().out)["scans"][0]
    assert scan["n_lines"] == 0 and scan["n_invalid"] == n_invalid


def test_directory_and_binary_inputs(tmp_path):
    result = hw2("lines", str(tmp_path))
    assert result.returncode == 2 and "is a directory" in result.stderr
    binary = tmp_path / "scan.csv"
    binary.write_bytes(bytes(range(256)))
    result = hw2("lines", str(binary))
    assert result.returncode == 2 and "not a text file" in result.stderr


def test_data_scans_regenerates_the_committed_bytes():
    before = [p.read_bytes() for p in course_scan_paths()]
    result = hw2("data", "scans", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["targets"]["scans"]["files"] == 3
    assert [p.read_bytes() for p in course_scan_paths()] == before
