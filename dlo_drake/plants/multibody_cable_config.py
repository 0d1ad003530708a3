"""`plant: !MultibodyCable {...}`: the configuration of the MultibodyPlant cable.

The cable is a chain of rigid capsule links lying on a table under gravity, with Coulomb friction
and bending stiffness from E I (dlo_drake.plants.multibody_cable, docs/method.md 5.1). This
module holds only the schema and its validation, so that the scenario schema can import it
without importing Drake's MultibodyPlant.
"""

import dataclasses
import math
import typing

from dlo_drake.errors import UserError


class CableConfigError(UserError):
    """A `!MultibodyCable` field out of range; the message names the field (exit 2)."""


# Largest MultibodyPlant time step the model accepts, s. The joints are implicit and stay stable
# beyond it, but at larger steps the links fall through the table's contact layer and the shape
# drifts from the small-step one (benchmarks/multibody_cost.py, section 2, measures both).
MAX_TIME_STEP = 0.02


@dataclasses.dataclass
class MultibodyCable:
    """`plant: !MultibodyCable {...}`, the DLO as a chain of rigid capsule links in a Drake
    MultibodyPlant, lying on the table under gravity with Coulomb friction; its end links are
    clamped in two tools that the planar command moves by stiff implicit PD joints."""

    # Rigid links per feature-point segment l_s (>= 1); the end links are clamped in the tools.
    links_per_segment: int = 2
    time_step: float = 0.01  # MultibodyPlant discrete (SAP) time step, s, <= 0.02.
    # Coulomb friction coefficient cable-table (>= 0). Laminate tabletops give 0.2-0.4 to the
    # plastics on them (docs/method.md 5.1, Parameters); the middle of that range.
    friction: float = 0.3
    density: float = 1400.0  # Mass density of the cable, kg/m^3 (PVC: 1300-1450).
    # Bending damping time tau, s: each joint's damping is tau times its stiffness E I / l.
    damping_time: float = 0.05
    contact_stiffness: float = 1.0e4  # Point-contact stiffness of the cable on the table, N/m.
    # Contact capsules per link: 1 (its first half's) or 2 (both halves').
    contacts_per_link: int = 1
    settle_time: float = 3.0  # Longest time the laid cable is let settle at start, s.
    # The run fails (plant_failed) when the chain's end is this fraction of L off its tool.
    max_stretch: float = 0.02

    def problem(self, field: str) -> str | None:
        """The first value out of range, as "`field`.<name>: expected ..., got ...", or None
        (the scenario's check: dlo_drake.registry)."""
        try:
            validate(self, "", field)
        except CableConfigError as error:
            return str(error).removeprefix(": ")
        return None


def validate(config: MultibodyCable, where: str = "scenario", field: str = "plant") -> None:
    """Check the fields' ranges.

    Args:
        config: the plant's configuration.
        where: the file and scenario, for the message.
        field: the configuration's field in the scenario.

    Raises:
        CableConfigError: naming the field (``plant.<field>``) and what was expected.
    """

    def fail(name: str, expected: str, value) -> typing.NoReturn:
        raise CableConfigError(f"{where}: {field}.{name}: expected {expected}, got {value!r}")

    def number(value) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool)

    links = config.links_per_segment
    if isinstance(links, bool) or not isinstance(links, int) or links < 1:
        fail("links_per_segment", "an integer >= 1", links)
    contacts = config.contacts_per_link
    if isinstance(contacts, bool) or contacts not in (1, 2):
        fail("contacts_per_link", "1 or 2", contacts)
    step = config.time_step
    if not (number(step) and math.isfinite(step) and 0 < step <= MAX_TIME_STEP):
        fail("time_step", f"a time step in (0, {MAX_TIME_STEP}] s", step)
    for name in ("density", "contact_stiffness", "settle_time", "max_stretch"):
        value = getattr(config, name)
        if not (number(value) and math.isfinite(value) and value > 0):
            fail(name, "a finite number > 0", value)
    for name in ("friction", "damping_time"):
        value = getattr(config, name)
        if not (number(value) and math.isfinite(value) and value >= 0):
            fail(name, "a finite number >= 0", value)
