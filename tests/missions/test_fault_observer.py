"""The fault filter in front of the piece observer forwards everything the skills ask of the camera."""

from __future__ import annotations

import numpy as np

from skills.nodes.cell import PieceObservation
from skills.nodes.observers import CameraObserver
from trees.wiring import FaultFilteredObserver


class _NoFaults:
    def filter_detections(self, detections):
        return detections


class _Camera:
    def __init__(self) -> None:
        self.calls: list = []

    def observe(self, views, letters, assembly_top=None, placed_centres=None):
        self.calls.append(("observe", assembly_top, None if placed_centres is None else len(placed_centres)))
        centres = np.array([[0.4, 0.2, 0.0125]])
        return [PieceObservation(letters[0], centres, np.eye(6) * 1e-6, 0.025)]

    def check_assembly(self, views, placed):
        self.calls.append(("check_assembly", len(placed)))
        return ["in place"] * len(placed)


class _OldCamera:
    def observe(self, views, letters):
        return []


def test_forwards_the_assembly_search_and_the_whole_assembly_check():
    camera = _Camera()
    observer = FaultFilteredObserver(camera, _NoFaults())
    assert observer.observe([], ("V",), assembly_top=0.08, placed_centres=np.zeros((4, 3)))[0].letter == "V"
    assert observer.check_assembly([], [("V", np.zeros((4, 3))), ("L", np.zeros((4, 3)))]) == ["in place"] * 2
    assert camera.calls == [("observe", 0.08, 4), ("check_assembly", 2)]


def test_an_observer_without_the_assembly_search_is_asked_without_it():
    observer = FaultFilteredObserver(_OldCamera(), _NoFaults())
    assert observer.observe([], ("V",), assembly_top=0.08, placed_centres=np.zeros((4, 3))) == []
    assert not hasattr(observer, "check_assembly")


def test_every_camera_check_reaches_verify_through_the_filter():
    # Fault seed 103106: stray_points was not forwarded, so Verify in every fault trial skipped it.
    methods = [name for name in vars(CameraObserver) if not name.startswith("_") and callable(vars(CameraObserver)[name])]
    assert {"observe", "observe_placed", "stray_points", "check_assembly"} <= set(methods)
    camera = type("FullCamera", (), {name: (lambda self, *a, _n=name, **k: _n) for name in methods})()
    observer = FaultFilteredObserver(camera, _NoFaults())
    for name in methods:
        assert hasattr(observer, name), name
    assert observer.stray_points([], np.zeros((0, 3)), np.zeros((1, 3))) == "stray_points"
