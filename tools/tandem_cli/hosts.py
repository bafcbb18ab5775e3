"""The hosts file of `tandem run --hosts FILE`: which service runs on which host, each host's
address, and how DDS discovers the others.

    network: 198.18.0.0/24        # the hosts' subnet, inside 198.18.0.0/15
    discovery: multicast          # or peers: unicast discovery to every host's address
    hosts:
      ground: {address: 198.18.0.10, services: [force-bridge, admittance]}
      ...

On one machine every host is a network namespace (netns.py); the addresses are from the
benchmarking range 198.18.0.0/15 (RFC 2544), which no real network routes, so a namespaced
run can never be confused with a machine on the LAN."""

import ipaddress
import os
import re
from dataclasses import dataclass

import yaml

from .errors import UsageError

ALLOWED_RANGE = ipaddress.ip_network("198.18.0.0/15")
DISCOVERY = ("multicast", "peers")
# Host names become part of namespace names (tandem-<pid>-<host>) and of file names.
_HOST_NAME = re.compile(r"^[a-z][a-z0-9-]{0,19}$")
RESERVED = ("bridge",)  # the namespace that joins the hosts


@dataclass(frozen=True)
class Host:
    name: str
    address: str
    services: tuple


@dataclass(frozen=True)
class Layout:
    path: str
    network: ipaddress.IPv4Network
    discovery: str
    hosts: tuple  # Host, in file order

    def host_of(self, service):
        return next(host for host in self.hosts if service in host.services)

    def names(self):
        return [host.name for host in self.hosts]

    def peers(self):
        return [host.address for host in self.hosts]


def load(path, services):
    """The layout in path, checked against the compose file's services (each on one host)."""
    where = f"--hosts {path!r}"
    try:
        with open(path, encoding="utf-8") as handle:
            document = yaml.safe_load(handle)
    except FileNotFoundError:
        raise UsageError(f"{where}: no such file") from None
    except (OSError, yaml.YAMLError) as error:
        raise UsageError(f"{where}: cannot read it as YAML: {error}") from None
    if not isinstance(document, dict):
        raise UsageError(f"{where}: expected a mapping with keys network, discovery, hosts")
    unknown = sorted(set(document) - {"network", "discovery", "hosts"})
    if unknown:
        raise UsageError(f"{where}: unknown key {unknown[0]!r}: expected network, discovery, "
                         f"hosts")
    network = _network(document.get("network", "198.18.0.0/24"), where)
    discovery = document.get("discovery", "multicast")
    if discovery not in DISCOVERY:
        raise UsageError(f"{where}: discovery {discovery!r}: expected multicast or peers")
    entries = document.get("hosts")
    if not isinstance(entries, dict) or not entries:
        raise UsageError(f"{where}: hosts: expected a mapping of host names to "
                         f"{{address, services}}")
    hosts, placed, addresses = [], {}, {}
    for name, entry in entries.items():
        key = f"{where}: hosts.{name}"
        if not isinstance(name, str) or not _HOST_NAME.match(name) or name in RESERVED:
            raise UsageError(f"{where}: host name {name!r}: expected lower-case letters, digits "
                             f"and '-', starting with a letter, at most 20 characters, not "
                             f"{', '.join(RESERVED)}")
        if not isinstance(entry, dict) or set(entry) - {"address", "services"}:
            raise UsageError(f"{key}: expected a mapping with keys address and services")
        address = _address(entry.get("address"), network, key)
        if address in addresses:
            raise UsageError(f"{key}: address {address} is also host {addresses[address]!r}'s")
        addresses[address] = name
        names = entry.get("services")
        if not isinstance(names, list) or not names:
            raise UsageError(f"{key}.services: expected a non-empty list of service names")
        for service in names:
            if service not in services:
                raise UsageError(f"{key}.services: unknown service {service!r}; services are: "
                                 f"{', '.join(services)}")
            if service in placed:
                raise UsageError(f"{key}.services: {service!r} is already on host "
                                 f"{placed[service]!r}: expected each service on one host")
            placed[service] = name
        hosts.append(Host(name=name, address=address, services=tuple(names)))
    missing = [service for service in services if service not in placed]
    if missing:
        raise UsageError(f"{where}: no host for {', '.join(repr(s) for s in missing)}: "
                         f"expected every service of the compose file on one host")
    return Layout(path=os.path.abspath(path), network=network, discovery=discovery,
                  hosts=tuple(hosts))


def _network(text, where):
    try:
        network = ipaddress.ip_network(str(text), strict=True)
    except ValueError:
        raise UsageError(f"{where}: network {text!r}: expected an IPv4 subnet such as "
                         f"198.18.0.0/24") from None
    if network.version != 4 or not network.subnet_of(ALLOWED_RANGE) or network.prefixlen > 29:
        raise UsageError(f"{where}: network {text}: expected a subnet of {ALLOWED_RANGE} "
                         f"(the benchmarking range, routed nowhere) of /29 or larger")
    return network


def _address(text, network, key):
    try:
        address = ipaddress.ip_address(str(text))
    except ValueError:
        raise UsageError(f"{key}.address {text!r}: expected an IPv4 address in "
                         f"{network}") from None
    if address not in network or address in (network.network_address,
                                             network.broadcast_address):
        raise UsageError(f"{key}.address {address}: expected a host address in {network}")
    return str(address)
