"""A stand-in for the two robots that speaks their LCM protocol (`dlo-drake fake-station`).

Both arms in a MultibodyPlant behind Drake's own iiwa LCM driver systems (`BuildIiwaControl`:
IiwaCommandReceiver, a position controller, IiwaStatusSender, status every 5 ms on
IIWA_STATUS<suffix>, commands read from IIWA_COMMAND<suffix>), the mass-spring DLO following the
tools, and its points published on the shape channel as drake.lcmt_scope. It runs paced at real
time (or faster) until stopped.
"""

import numpy as np
from pydrake.lcm import DrakeLcm, DrakeLcmParams
from pydrake.manipulation import BuildIiwaControl, IiwaDriver
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.lcm import LcmInterfaceSystem

from dlo_drake import stop
from dlo_drake.dlo import DloParams
from dlo_drake.hardware.lcm_io import DloPointsPublisher
from dlo_drake.plants.iiwa_station import add_arms_and_dlo


class FakeStation:
    """The fake station's Diagram and Simulator.

    Args:
        config: the scenario's IiwaLcm settings (URL, channels, the simulation's time step).
        params: the DLO.
        initial_points: the initial shape (N, 2) in m: the arms start clamping its ends.
    """

    def __init__(self, config, params: DloParams, initial_points: np.ndarray):
        builder = DiagramBuilder()
        arms_and_dlo = add_arms_and_dlo(builder, config, params, initial_points)
        # One LCM bus per arm: the suffix makes IIWA_STATUS into IIWA_STATUS_LEFT, etc.
        self._buses = []
        for arm, suffix in zip(
            arms_and_dlo.arms,
            (config.left_channel_suffix, config.right_channel_suffix),
            strict=True,
        ):
            bus = DrakeLcm(DrakeLcmParams(lcm_url=config.lcm_url, channel_suffix=suffix))
            builder.AddNamedSystem(f"{arm.name}.lcm", LcmInterfaceSystem(bus))
            BuildIiwaControl(
                builder,
                bus,
                arms_and_dlo.plant,
                arm.instance,
                IiwaDriver(control_mode="position_only"),
                arm.controller_plant,
            )
            self._buses.append(bus)
        publisher = builder.AddNamedSystem(
            "dlo_points_publisher",
            DloPointsPublisher(
                config.lcm_url, config.shape_channel, params.num_points, config.dlo_period
            ),
        )
        builder.Connect(arms_and_dlo.dlo_points, publisher.get_input_port())
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.simulator.set_target_realtime_rate(config.realtime_rate)
        self.simulator.set_monitor(
            lambda context: (
                EventStatus.ReachedTermination(self.diagram, "stop requested")
                if stop.requested()
                else EventStatus.Succeeded()
            )
        )
        self.simulator.Initialize()

    def run(self, duration: float = float("inf")) -> float:
        """Simulate until `duration` s of simulated time or until interrupted; returns the time
        reached."""
        with stop.running():
            self.simulator.AdvanceTo(duration)
        return self.simulator.get_context().get_time()
