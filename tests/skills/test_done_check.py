"""The assembly tree's final check: all cells booked is not enough while a placed piece was reported off its
cells after it was placed (a recovery that gave up leaves it booked)."""

from __future__ import annotations

from pathlib import Path

import yaml

from skills.nodes.conditions import pieces_found_off
from world_model.failures import Failure, FailureCategory
from world_model.state import AssemblySection, PlacedPiece

LIB = Path(__file__).parents[2] / "trees" / "missions" / "lib" / "assembly.yaml"


def off(piece: str, time: float) -> Failure:
    return Failure(time, FailureCategory.PLACEMENT, "misaligned", "root/verify", f"piece {piece} is 9 mm off", piece)


def test_a_piece_reported_off_after_the_last_placement_is_found_and_an_earlier_report_is_not():
    assembly = AssemblySection("t", ())
    assembly.placed = [PlacedPiece("V", ((0, 0, 0),), 10.0), PlacedPiece("L", ((1, 0, 0),), 30.0)]
    assert pieces_found_off(assembly, []) == []
    assert pieces_found_off(assembly, [off("V", 35.0)]) == ["V"]
    # Before L's placement at 30 s: L's Verify checked the whole assembly since (or L was placed again).
    assert pieces_found_off(assembly, [off("V", 20.0), off("L", 20.0)]) == []
    assert pieces_found_off(assembly, [off("T", 40.0)]) == []  # not placed: nothing booked to doubt
    slip = Failure(40.0, FailureCategory.GRASP, "slip", "root/place", "left the gripper", "V")
    assert pieces_found_off(assembly, [slip, off("L", 30.0), off("V", 41.0)]) == ["L", "V"]
    assert pieces_found_off(AssemblySection("t", ()), [off("V", 35.0)]) == []


def test_the_assembly_tree_ends_in_success_only_through_both_checks():
    build = yaml.safe_load(LIB.read_text())["subtrees"]["Assemble"]["Sequence"]["children"][2]["Fallback"]
    done = build["children"][1]["Sequence"]
    assert done["name"] == "done"
    assert [next(iter(child)) for child in done["children"]] == ["AssemblyComplete", "NoPieceFoundOff"]
