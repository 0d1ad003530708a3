"""The controller's N feature points on a DLO simulated with a different number of masses."""

from pydrake.systems.framework import LeafSystem

from dlo_drake.shapes import resample_by_arc_length


class FeaturePoints(LeafSystem):
    """``dlo_points`` of the plant (2 x plant_num_points, m) in, the N points at equal fractions
    of its arc length out (2N, m): what the controller's N-point model of the DLO measures.

    .. pydrake_system::

        name: FeaturePoints
        input_ports:
        - plant_dlo_points
        output_ports:
        - dlo_points
    """

    def __init__(self, plant_num_points: int, num_points: int):
        super().__init__()
        self._input = self.DeclareVectorInputPort("plant_dlo_points", 2 * plant_num_points)
        self._num_points = num_points
        self.DeclareVectorOutputPort("dlo_points", 2 * num_points, self._calc)

    def _calc(self, context, output):
        points = self._input.Eval(context).reshape(-1, 2)
        output.SetFromVector(resample_by_arc_length(points, self._num_points).reshape(-1))
