"""LCM URLs for tests that talk across processes: multicast on the loopback (ttl=0) at a port
no other process holds, so concurrent test runs on one machine do not hear each other."""

import socket


def free_udpm_url(group: str = "239.255.76.67") -> str:
    """A udpm URL with ttl=0 on a UDP port the kernel has just handed out as free (a port
    derived from the pid, among a few dozen, is shared by concurrent test runs that then read
    each other's messages)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("", 0))
        port = probe.getsockname()[1]
    return f"udpm://{group}:{port}?ttl=0"
