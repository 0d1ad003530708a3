"""Views of a run in Drake's Meshcat: a live visualizer system and self-contained HTML replays."""

from dlo_drake.viz.meshcat_viz import DloMeshcatVisualizer, look_down_at, replay_html

__all__ = ["DloMeshcatVisualizer", "look_down_at", "replay_html"]
