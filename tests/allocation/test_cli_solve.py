"""`swarmot solve`: files in, assignment out, clear errors."""

import json

from swarmot.cli import main


def test_case_study_reproduces_paper(capsys):
    assert main(["solve", "--case-study"]) == 0
    out = capsys.readouterr().out
    assert "drone 1 -> waypoint 8" in out and "reproduced" in out and "NOT" not in out


def test_json_and_csv_inputs(tmp_path, capsys):
    (tmp_path / "u.json").write_text(json.dumps({"gamma": [[1, 5], [5, 1]]}))
    assert main(["solve", str(tmp_path / "u.json"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["assignment"] == [1, 0]
    (tmp_path / "g.csv").write_text("1,5\n5,1\n")
    (tmp_path / "d.csv").write_text("9,0\n0,0\n")
    assert main(["solve", str(tmp_path / "g.csv"), "--delta", str(tmp_path / "d.csv")]) == 0
    assert "drone 1 -> waypoint 1" in capsys.readouterr().out


def test_bad_files_give_one_line(tmp_path, capsys):
    cases = {
        "a.json": ("{not json", "not valid JSON"),
        "b.json": ('{"gamma": [[1]], "gama": 1}', "unknown field(s) gama"),
        "c.csv": ("1,2\n3\n", "row 2 has 1 columns"),
        "d.json": ('{"gamma": [[1, 1], [1, 1], [1, 1]], "row_bounds": [1, 1]}', "more drones than waypoints"),
        "e.txt": ("1", "unsupported file type"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        assert main(["solve", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and err.count("\n") == 1
    assert main(["solve", str(tmp_path / "missing.json")]) == 2
    assert main(["solve"]) == 2
