"""A one-line live status of a running simulation on a terminal."""

import sys


class StatusLine:
    """Shows iteration, kappa / K and e_mean on one terminal line, rewritten in place.

    Args:
        name: the scenario's name, shown first.
        enabled: show anything at all (False off a terminal or with --quiet).
    """

    def __init__(self, name: str, enabled: bool):
        self._name = name
        self._enabled = enabled
        self._shown = False

    def show(self, status: dict) -> None:
        """Show a simulation's progress report (see dlo_drake.simulation.run)."""
        if not self._enabled:
            return
        line = (
            f"{self._name}: iteration {status['iteration']}/{status['budget']}  "
            f"kappa {status['kappa']}/{status['K']}  e_mean {status['e_mean_m'] * 1e3:.2f} mm"
        )
        sys.stderr.write(f"\r\x1b[K{line}")
        sys.stderr.flush()
        self._shown = True

    def clear(self) -> None:
        """Erase the line, if one was shown."""
        if self._shown:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()
