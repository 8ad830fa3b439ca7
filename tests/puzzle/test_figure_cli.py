"""`soma figure check` and `soma figure list`: output, exit codes, one-line errors."""

import pytest

from trees.cli.main import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_check_cube_prints_counts_order_and_layers(capsys):
    code, out, err = run(capsys, "figure", "check", "cube")
    assert code == 0 and err == ""
    assert "solutions: 11520 (480 up to rotation, 240 up to rotation and reflection)" in out
    assert "built from above: yes, 11520 of 11520" in out
    order_line = next(line for line in out.splitlines() if line.startswith("its order"))
    assert sorted(order_line.split(": ", 1)[1].replace(",", "").split()[1::2]) == sorted("VLTZABP")
    assert "z=0   z=1   z=2" in out


def test_check_a_yaml_file(tmp_path, capsys):
    path = tmp_path / "slab.yaml"
    path.write_text("name: slab\nlayers:\n" + "  - |\n    #########\n    #########\n    #########\n")
    code, out, _ = run(capsys, "figure", "check", str(path))
    assert code == 1
    assert "no solution: the search of every placement found none in" in out


def test_check_canopy_cannot_be_built_from_above(capsys):
    code, out, _ = run(capsys, "figure", "check", "canopy")
    assert code == 1 and "built from above: no" in out and "solutions: 316" in out


def test_bad_figure_is_a_one_line_error_with_exit_code_2(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\ncells:\n  - [0, 0, 0]\n  - [0, 0, 0]\n")
    code, out, err = run(capsys, "figure", "check", str(path))
    assert code == 2 and out == ""
    assert err.strip().count("\n") == 0
    assert f"{path}:4: duplicate cell (0, 0, 0)" in err
    code, _, err = run(capsys, "figure", "check", "not_a_figure")
    assert code == 2 and "unknown figure 'not_a_figure'" in err


def test_list_shows_the_shipped_figures(capsys):
    code, out, _ = run(capsys, "figure", "list")
    assert code == 0
    assert {line.split()[0] for line in out.splitlines()} >= {
        "cube",
        "bathtub",
        "canopy",
        "chair",
        "steps",
        "tower",
    }


def test_help_is_available(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["figure", "check", "--help"])
    assert exc.value.code == 0
    assert "built from above" in " ".join(capsys.readouterr().out.split())
