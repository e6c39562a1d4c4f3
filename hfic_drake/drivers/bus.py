"""The LCM bus of the two processes: its URL, checked before anything runs.

The default is Drake's own URL with ttl=0: the messages stay on this host. A ttl above 0
sends them onto the network, where anyone could command the arm, so it needs an explicit
`--allow-network`. UDP multicast between processes needs a route to the group; without one
LCM delivers inside one process only (measured: 0 of 100 messages between processes), so
the commands check the route first and say how to add it.
"""

import socket
import urllib.parse

from ..scenario.schema import UserError

# Drake's default (DrakeLcm().get_lcm_url() of pydrake 1.51, LCM's own default; a test
# checks it), written here so that `hfic --help` needs no pydrake.
DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
ROUTE_FIX = "sudo ip link set lo multicast on && sudo ip route add 224.0.0.0/4 dev lo"


def parse_url(url: str, allow_network: bool = False) -> tuple[str, int, int]:
    """(group, port, ttl) of a `udpm://GROUP:PORT?ttl=N` URL; a one-line UserError for
    anything else, or for ttl > 0 without `allow_network`."""
    parsed = urllib.parse.urlparse(url)
    if parsed.scheme == "memq":
        raise UserError(f"--lcm {url}: memq:// is inside one process; the robot and the "
                            "controller are two: give a udpm:// URL")
    if parsed.scheme != "udpm" or not parsed.hostname or parsed.port is None:
        raise UserError(f"--lcm {url}: expected udpm://GROUP:PORT?ttl=N, e.g. "
                            f"{DEFAULT_URL}")
    try:
        first = int(parsed.hostname.split(".")[0])
        socket.inet_aton(parsed.hostname)
    except (ValueError, OSError):
        raise UserError(f"--lcm {url}: {parsed.hostname} is not an IPv4 address") from None
    if not 224 <= first <= 239:
        raise UserError(f"--lcm {url}: {parsed.hostname} is not a multicast group "
                            "(224.0.0.0 to 239.255.255.255)")
    query = urllib.parse.parse_qs(parsed.query)
    try:
        ttl = int(query.get("ttl", ["0"])[0])
    except ValueError:
        raise UserError(f"--lcm {url}: ttl must be an integer") from None
    if ttl > 0 and not allow_network:
        raise UserError(f"--lcm {url}: ttl={ttl} sends the arm's messages onto the "
                            "network, where anyone could command it; give --allow-network "
                            "if that is meant, or use ttl=0 (this host only)")
    return parsed.hostname, parsed.port, ttl


def check_route(group: str, port: int) -> None:
    """A one-line UserError, with the fix, when the host has no route to `group`."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect((group, port))  # (UDP: nothing is sent; the kernel picks the route)
    except OSError as e:
        raise UserError(
            f"no route to the LCM multicast group {group} ({e.strerror}): the two processes "
            f"would not hear each other; add one: {ROUTE_FIX}") from None
    finally:
        probe.close()


def open_bus(url: str, allow_network: bool = False):
    """The DrakeLcm of a checked URL."""
    from pydrake.lcm import DrakeLcm

    group, port, _ = parse_url(url, allow_network)
    check_route(group, port)
    return DrakeLcm(url)
