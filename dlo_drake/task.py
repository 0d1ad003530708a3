"""The task's initial and desired shapes, made from a scenario."""

import numpy as np

from dlo_drake.dlo import DloParams
from dlo_drake.scenario import Scenario, ScenarioError, ShapeConfig
from dlo_drake.shapes import (
    ShapeError,
    family_shape,
    is_self_intersecting,
    reverse,
    validate_points,
)


def make_shape(config: ShapeConfig, params: DloParams, field: str) -> np.ndarray:
    """(N, 2) the shape `config` describes for the DLO `params`, in m.

    Raises:
        ScenarioError: naming `field` when the shape cannot represent this DLO.
    """
    try:
        if config.points:
            points = validate_points(
                config.points, params.num_points, params.segment_length, name=f"{field}.points"
            )
        else:
            points = family_shape(
                config.family,
                params.length,
                params.num_points,
                translation=config.position,
                rotation=np.deg2rad(config.rotation_deg),
                mirror=config.mirror,
            )
    except ShapeError as error:  # A point list's error already names `field`.points.
        raise ScenarioError(str(error) if config.points else f"{field}: {error}") from None
    if config.reverse:
        points = reverse(points)
    if is_self_intersecting(points):
        raise ScenarioError(f"{field}: the shape crosses itself; a planar DLO cannot take it")
    return points


def plant_initial_shape(scenario: Scenario, where: str = "scenario") -> np.ndarray:
    """(N', 2) the initial shape for the DLO the plant simulates (`plant_dlo`), in m: the same
    task, made for that DLO (its length and number of points)."""
    params = scenario.plant_dlo_params()
    return make_shape(scenario.task.initial, params, f"{where}: task.initial (plant_dlo)")


def task_shapes(scenario: Scenario, where: str = "scenario") -> tuple[np.ndarray, np.ndarray]:
    """The initial and desired shapes (N, 2) of a scenario, in m."""
    params = scenario.dlo_params()
    return tuple(
        make_shape(getattr(scenario.task, role), params, f"{where}: task.{role}")
        for role in ("initial", "desired")
    )
