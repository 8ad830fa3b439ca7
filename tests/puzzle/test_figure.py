"""Figures from YAML (cells or ASCII layers), their validation errors, and the shipped figures."""

import pytest

from world_model.puzzle import solver
from world_model.puzzle.figure import (
    CUBE,
    FigureError,
    figure_from_cells,
    load_figure,
    named_figure,
    named_figures,
    parse_figure,
    render_layers,
)
from world_model.puzzle.figure_check import check_figure

BATHTUB_LAYERS = """\
name: tub
layers:
  - |
    #####
    #####
    #####
  - |
    #####
    #...#
    #####
"""


def cells_yaml(cells, name="f"):
    return f"name: {name}\ncells:\n" + "".join(f"  - [{x}, {y}, {z}]\n" for x, y, z in cells)


def test_layers_and_cells_give_the_same_figure():
    from_layers = parse_figure(BATHTUB_LAYERS, "tub.yaml")
    from_cells = parse_figure(cells_yaml(from_layers.cells, "tub"), "tub.yaml")
    assert from_layers.cells == from_cells.cells and len(from_layers.cells) == 27
    assert from_layers.size == (5, 3, 2)
    assert (1, 1, 1) not in from_layers.cells and (1, 1, 0) in from_layers.cells


def test_cells_are_shifted_in_x_and_y_but_not_in_z():
    shifted = [(x + 5, y - 2, z) for x, y, z in CUBE.cells]
    assert parse_figure(cells_yaml(shifted)).cells == CUBE.cells


@pytest.mark.parametrize(
    "text,message",
    [
        (cells_yaml(CUBE.cells[:26]), r"<text>: figure 'f' has 26 cells; expected exactly 27"),
        (
            cells_yaml(list(CUBE.cells[:26]) + [CUBE.cells[3]]),
            r"<text>:29: duplicate cell \(0, 1, 0\) \(first given on line 6\)",
        ),
        (cells_yaml([(x, y, z + 1) for x, y, z in CUBE.cells]), r"cannot rest on the floor: .* z = 1"),
        (
            cells_yaml(list(CUBE.cells[:26]) + [(0, 0, -1)]),
            r"<text>:29: cell \(0, 0, -1\) is below the floor",
        ),
        (
            cells_yaml(list(CUBE.cells[:26]) + [(9, 9, 0)]),
            r"not connected: 2 parts of 26, 1 cells .*\(9, 9, 0\)",
        ),
        ("name: x\ncells:\n  - [0, 0]\n", r"<text>:3: cell \[0, 0\] is not a list of three integers"),
        ("name: x\nlayers:\n  - |\n    ##\n    #x\n", r"<text>:5: layer 1 has 'x' at column 2"),
        (
            "name: x\nlayers:\n  - |\n    ...\n  - |\n    ###\n",
            r"<text>:3: .* cannot rest on the floor: the bottom layer is empty",
        ),
        ("name: x\n", r"needs exactly one of 'cells' or 'layers'"),
        ("name: x\ncells: []\nshape: 1\n", r"<text>:3: unknown key 'shape'"),
        ("- 1\n- 2\n", r"expected a mapping"),
        ("name: [x\n", r"<text>:\d+: not valid YAML"),
    ],
)
def test_validation_errors_say_where_and_what(text, message):
    with pytest.raises(FigureError, match=message):
        parse_figure(text)


def test_load_figure_reports_the_file(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(cells_yaml(CUBE.cells[:20]))
    with pytest.raises(FigureError, match=rf"{path}: figure 'f' has 20 cells"):
        load_figure(path)
    with pytest.raises(FigureError, match="cannot read"):
        load_figure(tmp_path / "missing.yaml")


def test_shipped_figures_load_and_are_solvable():
    names = named_figures()
    assert {"cube", "bathtub", "steps", "chair", "tower", "canopy"} <= set(names)
    counts = {name: solver.count_solutions(named_figure(name).cells) for name in names}
    assert counts["cube"] == 11520
    assert all(n > 0 for n in counts.values())
    with pytest.raises(FigureError, match="shipped figures: .*bathtub"):
        named_figure("no_such_figure")


def test_check_figure_bathtub_and_canopy():
    tub = check_figure(named_figure("bathtub"))
    assert tub.solutions == tub.buildable > 0 and tub.order is not None
    assert tub.up_to_rotation * 2 == tub.solutions  # a half turn about z is its only rotation
    canopy = check_figure(named_figure("canopy"))
    assert canopy.solutions == tub.solutions and canopy.buildable == 0 and canopy.order is None


def test_no_solution_is_reported_with_the_time():
    snake = figure_from_cells([(x, 0, 0) for x in range(27)], "snake")
    result = check_figure(snake)
    assert result.solutions == 0 and result.example is None and result.seconds >= 0


def test_render_layers_bottom_first():
    text = render_layers({(0, 0, 0): "A", (1, 0, 0): "B", (0, 1, 1): "C"})
    assert text.splitlines() == ["z=0   z=1", "AB    ..", "..    C."]


def test_cube_figure_uses_the_action_space_cell_order():
    from world_model.puzzle.action_space import CUBE_CELLS, cell_index

    assert CUBE.cells == CUBE_CELLS
    assert [cell_index(c) for c in CUBE.cells] == list(range(27))
