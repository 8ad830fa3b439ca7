"""ChoosePlacement (the shipped masked DQN) and ExactPlacement (the constrained exact planner, for a Fallback).

Both respect the graspable predicate: only placements a top-down transfer can reach from the piece's resting
pose after at most two flips on the regrasp stand, with room for the fingers, that leave the rest of the figure
buildable with the remaining pieces; among those, only the ones that need the fewest flips (a flip costs a pick
and place). A piece on the stand goes next.

A piece not seen now is planned as `unknown` (it can take any placement later, never the next one), so the build
goes on while the next looks search for it; when no plan exists even so, each seen piece's rest is doubted in
turn (a wrong rest estimate is the usual cause: the next look corrects it). Only when every relaxation fails is
there no legal placement.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from skills.nodes.base import ASSEMBLY_IN, CELL, FAILURES_IO, PIECES_IN, PLAN_IO, cell_of, report
from skills.nodes.flips import on_stand
from skills.nodes.geometry import RestingGrid, resting_grid
from skills.nodes.sequence import first_steps, flips_needed, plan_sequence
from trees.engine import Param, Port, Status, SyncAction, register_node
from world_model.state import AssemblySection, PieceLocation, PiecesSection, PlacementChoice, PlanSection

SUCCESS, FAILURE = Status.SUCCESS, Status.FAILURE


RESTING = (PieceLocation.ON_TABLE, PieceLocation.ON_STAND)


def table_grids(pieces: PiecesSection, assembly: AssemblySection, table_z: float) -> dict[str, RestingGrid]:
    """Resting grids of the pieces on the table or the stand that are still to be placed."""
    placed = set(assembly.placed_letters)
    return {k: resting_grid(e.cube_centres, e.cube_size, table_z) for k, e in pieces.estimates.items()
            if e.location in RESTING and k not in placed}


def stand_piece(grids: dict[str, RestingGrid], layout, table_z: float) -> str | None:
    """The letter of the piece resting on the regrasp stand, if any."""
    return next((k for k, g in sorted(grids.items()) if on_stand(g, layout, table_z)), None)


def unseen_letters(assembly: AssemblySection, grids: dict[str, RestingGrid]) -> frozenset[str]:
    """The pieces still to place that are not seen resting (planned as `unknown`)."""
    from world_model.puzzle.pieces import PIECE_LETTERS

    placed = set(assembly.placed_letters)
    return frozenset(k for k in PIECE_LETTERS if k not in placed and k not in grids)


def relaxations(assembly: AssemblySection, grids: dict[str, RestingGrid], first: str | None,
                rejected: set | frozenset = frozenset()) -> list[tuple[frozenset[str], str | None, bool, frozenset]]:
    """(unknown letters, first letter, direct first step, vetoed first steps) to plan with, strictest first:
    the pieces still to place that are not seen are unknown; then one seen piece (not the one on the stand)
    whose rest estimate is doubted as well; then, when the piece on the stand cannot go next, another piece
    first by a direct transfer (the stand is taken, so no flip) while the stand piece waits; last, all of
    these again without the rejected placements (a rejection was planned from a rest the piece may have left;
    trying it again costs a plan, the per-piece budget bounds it)."""
    missing = unseen_letters(assembly, grids)
    variants = [(missing, first, False), *((missing | {k}, first, False) for k in sorted(grids) if k != first)]
    if first is not None:
        variants.append((missing, None, True))
    veto = frozenset(rejected)
    return [(*v, veto) for v in variants] + ([(*v, frozenset()) for v in variants] if veto else [])


def feasible_first_steps(assembly: AssemblySection, grids: dict[str, RestingGrid], layout, rejected) -> list:
    """(letter, cells) first steps that keep a full constrained build possible and need the fewest flips (each
    flip costs a pick and place); with a piece on the stand, only that piece's. Pieces not seen are planned as
    unknown; if that leaves no step, each seen piece's rest is doubted in turn (`unknown_sets`)."""
    placed = [(p.letter, p.cells) for p in assembly.placed]
    first = stand_piece(grids, layout, layout.table_height)
    steps: list = []
    for unknown, first_letter, direct, veto in relaxations(assembly, grids, first, rejected):
        known = {k: g for k, g in grids.items() if k not in unknown}
        steps = first_steps(assembly.figure_cells, placed, known, layout, veto, first_letter=first_letter,
                            unknown=unknown, direct_first=direct)
        if steps:
            break
    if not steps:
        return steps
    occupied = assembly.occupied
    flips = [flips_needed(grids[k], cells, occupied, layout) for k, cells in steps]
    fewest = min(f for f in flips if f is not None)
    return [step for step, f in zip(steps, flips, strict=True) if f == fewest]


CANDIDATES_LOGGED = 5  # best (action, Q) pairs kept with a learned choice, enough to see how close the call was


class _Chooser(SyncAction):
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, ASSEMBLY_IN, PIECES_IN, PLAN_IO, FAILURES_IO)

    def _grids(self) -> dict[str, RestingGrid]:
        cell = cell_of(self)
        return table_grids(self.read("pieces"), self.read("assembly"), cell.layout.table_height)

    def _choose(self, plan: PlanSection, letter: str, cells, chooser: str, action: int = -1,
                **scores: object) -> Status:
        plan.placement = PlacementChoice(letter, tuple(cells), chooser, action, **scores)
        plan.choices.append(plan.placement)
        plan.grasp = None
        return SUCCESS


@register_node
class ExactPlacement(_Chooser):
    """Chooses the next placement with the exact constrained planner (a complete build order must exist)."""

    def execute(self) -> Status:
        """Write world.plan.placement, or record a sequence failure."""
        assembly, plan = self.read("assembly"), self.read("plan")
        grids = self._grids()
        layout = cell_of(self).layout
        placed = [(p.letter, p.cells) for p in assembly.placed]
        first = stand_piece(grids, layout, layout.table_height)
        order = None
        sets = relaxations(assembly, grids, first, plan.rejected)
        for unknown, first_letter, direct, veto in sets:
            known = {k: g for k, g in grids.items() if k not in unknown}
            order = plan_sequence(assembly.figure_cells, placed, known, layout, veto=veto,
                                  first_letter=first_letter, unknown=unknown, direct_first=direct)
            if order:
                break
        if not order:
            unseen = sorted(sets[0][0])
            report(self, "no_legal_placement",
                   f"no build order (top-down transfers after at most two flips) for the seen pieces "
                   f"{sorted(grids)} from their resting poses" + (f"; not seen: {', '.join(unseen)}" if unseen else ""),
                   unseen[0] if len(unseen) == 1 else None)
            return FAILURE
        letter, cells = order[0]
        return self._choose(plan, letter, cells, "exact")


@register_node
class ChoosePlacement(_Chooser):
    """Chooses the next placement with the shipped masked DQN (cube only), masked by the graspable predicate."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("checkpoint", str, "", doc="policy checkpoint (empty: the shipped one)"),
    )

    def execute(self) -> Status:
        """Write world.plan.placement, or FAILURE (the Fallback then asks the exact planner)."""
        from world_model.puzzle.action_space import N_ACTIONS, cells_mask, encode
        from world_model.puzzle.completion import pieces_mask
        from world_model.puzzle.figure import CUBE
        from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
        from world_model.puzzle.rotations import normalize, orientations

        assembly, plan = self.read("assembly"), self.read("plan")
        if frozenset(assembly.figure_cells) != frozenset(CUBE.cells):
            return FAILURE  # the policy was trained on the cube only
        cell = cell_of(self)
        if self.params["checkpoint"] and cell.policy_path is None:
            cell.policy_path = self.params["checkpoint"]
        grids = self._grids()
        steps = feasible_first_steps(assembly, grids, cell.layout, plan.rejected)
        if not steps:
            return FAILURE
        legal = np.zeros(N_ACTIONS, dtype=bool)
        by_action = {}
        for letter, cells in steps:
            shape = normalize(cells)
            orientation = orientations(piece_by_name(letter).cells).index(shape)
            anchor = tuple(int(min(c[k] for c in cells)) for k in range(3))
            action = encode(letter, orientation, anchor)
            legal[action] = True
            by_action[action] = (letter, cells)
        # The policy's state holds every piece still to place, seen or not (as in training).
        remaining = pieces_mask(k for k in PIECE_LETTERS if k not in assembly.placed_letters)
        try:
            actions, q = cell.placement_policy().ranked(cells_mask(assembly.occupied), remaining, -1, legal)
        except (OSError, ValueError, KeyError) as exc:
            # No usable checkpoint: not a failure of the run, the Fallback's exact planner decides.
            self.unavailable = str(exc)
            return FAILURE
        if len(actions) == 0 or int(actions[0]) not in by_action:
            return FAILURE
        action = int(actions[0])
        letter, cells = by_action[action]
        top = tuple((int(a), float(v)) for a, v in zip(actions[:CANDIDATES_LOGGED], q[:CANDIDATES_LOGGED], strict=True))
        return self._choose(plan, letter, cells, "dqn", action, q_value=float(q[0]), mask_size=int(legal.sum()),
                            candidates=top)
