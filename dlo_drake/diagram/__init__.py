"""Wires the closed loop of a scenario into one Drake Diagram (`build_diagram`), with typed
handles to what a run reads (`ClosedLoop`). The plant and shape-source types come from
dlo_drake.registry."""

from dlo_drake.diagram.builder import build_diagram
from dlo_drake.diagram.closed_loop import ClosedLoop

__all__ = ["ClosedLoop", "build_diagram"]
