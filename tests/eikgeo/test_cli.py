"""Argument parsing of the ``eikgeo`` command."""

from pathlib import Path

import pytest

from eikgeo import cli
from eikgeo.report import PART_MODULES


def test_parts_match_report_modules():
    assert tuple(PART_MODULES) == cli.PARTS


def test_list(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    for part in cli.PARTS:
        assert part in out


def test_report_options_parse(tmp_path):
    args = cli.build_parser().parse_args(
        ["report", "--out", str(tmp_path / "o"), "--assets", str(tmp_path), "--faust", str(tmp_path),
         "--quick", "--jobs", "3"])
    assert args.command == "report" and args.out == tmp_path / "o" and args.assets == tmp_path
    assert args.quick and args.jobs == 3


def test_segment_options_parse(tmp_path):
    args = cli.build_parser().parse_args(
        ["segment", "--out", str(tmp_path), "--image", "x.png", "--box", "1, 2,30,40", "--sigma", "1.5"])
    assert args.image == Path("x.png") and args.box == (1, 2, 30, 40) and args.sigma == 1.5


@pytest.mark.parametrize("argv, message", [
    (["report", "--out", "o", "--jobs", "0"], "must be a positive integer; got 0"),
    (["report", "--out", "o", "--jobs", "two"], "must be a positive integer; got 'two'"),
    (["maze", "--out", "o", "--assets", "/no/such/dir"], "/no/such/dir does not exist"),
    (["segment", "--out", "o", "--box", "1,2,3"], "must be four numbers X0,Y0,X1,Y1"),
    (["segment", "--out", "o", "--sigma", "-1"], "must be a finite number > 0"),
    (["pool"], "the following arguments are required: --out"),
])
def test_bad_options_exit_2_with_a_message(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.build_parser().parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_box_without_image_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["segment", "--out", str(tmp_path), "--box", "1,2,30,40"])
    assert exc.value.code == 2
    assert "--box needs --image" in capsys.readouterr().err


def test_out_must_be_a_directory(tmp_path, capsys):
    file = tmp_path / "f"
    file.write_text("x")
    assert cli.main(["pool", "--out", str(file)]) == 2
    assert "is not a directory" in capsys.readouterr().err
