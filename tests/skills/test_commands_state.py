"""The command channel and the world model's sections."""

from __future__ import annotations

import numpy as np
import pytest

from skills.commands import CommandChannel, ScriptedCommands, parse_command
from world_model.failures import Failure, FailureCategory
from world_model.state import PieceEstimate, PieceLocation, PlacedPiece, WorldModel


def test_parse_command_accepts_keys_and_synonyms():
    assert parse_command(" S\n") == "start"
    assert parse_command("halt") == "stop"
    assert parse_command("again") == "retry"
    assert parse_command("dance") is None


def test_scripted_commands_arrive_when_due_and_in_order():
    channel = CommandChannel([ScriptedCommands([(2.0, "retry"), (1.0, "stop")])])
    assert channel.poll(0.5) == []
    assert [c.name for c in channel.poll(1.0)] == ["stop"]
    assert [c.name for c in channel.poll(5.0)] == ["retry"]
    assert [c.name for c in channel.log] == ["stop", "retry"]
    with pytest.raises(ValueError):
        ScriptedCommands([(0.0, "dance")])


def test_world_model_sections_track_assembly_and_failures():
    world = WorldModel()
    world.assembly.figure_cells = ((0, 0, 0), (1, 0, 0), (0, 1, 0))
    assert not world.assembly.complete
    world.assembly.placed.append(PlacedPiece("V", ((0, 0, 0), (1, 0, 0), (0, 1, 0)), 3.0))
    assert world.assembly.complete and world.assembly.placed_letters == ("V",)
    assert world.assembly.remove("V") is not None and not world.assembly.placed
    world.pieces.estimates["L"] = PieceEstimate("L", np.zeros((4, 3)), np.diag([4e-6] * 3 + [1e-4] * 3), 0.0)
    assert world.pieces.at(PieceLocation.ON_TABLE) == ("L",)
    assert world.pieces.estimates["L"].position_sigma == pytest.approx(0.002)
    world.failures.record(Failure(1.0, FailureCategory.GRASP, "slip", "place", "lost"))
    assert world.failures.pending is not None
    assert world.failures.by_category()[FailureCategory.GRASP] == 1
    assert set(world.entries()) == set(WorldModel.entry_types())
