"""Hosts as network namespaces on one machine, and the faults of the links between them.

Layout of a run with runner pid P (names unique per run, so parallel runs never meet):

    tandem-P-bridge   a namespace holding the Linux bridge br0 (multicast snooping off, so
                      DDS discovery reaches every port) and one veth end per host, port<i>
    tandem-P-<host>   one namespace per host: lo, and eth0 (the other veth end) with the
                      host's address, a multicast route on eth0 for DDS discovery

Every veth is created directly inside its namespaces, so nothing ever appears in the
machine's own namespace, and deleting the namespaces removes the links and their qdiscs.
Nothing in a namespace can reach the machine's network: the bridge has no uplink.

Link faults act on the host's link, in both directions:
    netem      `tc qdisc replace ... root netem delay D [J] [loss L%]` on both ends (the
               host's eth0 and its bridge port). A kernel without the netem qdisc
               (CONFIG_NET_SCH_NETEM unset: "Specified qdisc kind is unknown") gets the same
               from NFQUEUE: iptables rules in the host's namespace queue every packet in and
               out of eth0 to tandem-netdelay, which releases each after its delay.
    partition  the bridge port down for D seconds (the host loses carrier), then up again

Cleanup runs in Network.remove() (called from a finally block and at exit); namespaces left
by a runner that was SIGKILLed are removed by the next runner (remove_stale)."""

import atexit
import os
import re
import signal
import subprocess
import time

from .errors import RunFailure, UsageError

PREFIX = "tandem-"
BRIDGE = "bridge"
HOST_IFACE = "eth0"
# NFQUEUE is an xtables target; iptables-nft would turn it into nft's queue expression,
# which needs a kernel option (NFT_QUEUE) that the legacy path does not.
IPTABLES = "iptables-legacy"
_OWNED = re.compile(r"^tandem-(\d+)-[a-z0-9-]+$")


def _ip(*args, check=True):
    return _run(["ip", *args], check)


def _run(argv, check=True):
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=30)
    except FileNotFoundError:
        raise UsageError(f"{argv[0]}: not found; --hosts needs iproute2 (ip, tc): "
                         f"tools/install-deps.sh installs it") from None
    if check and done.returncode != 0:
        raise RunFailure(f"{' '.join(argv)} failed (exit code {done.returncode}): "
                         f"{done.stderr.strip() or done.stdout.strip()}")
    return done


def check_available():
    """--hosts needs root (CAP_NET_ADMIN and /run/netns) and the ip and tc tools."""
    if os.geteuid() != 0:
        raise UsageError("--hosts: creating network namespaces needs root (CAP_NET_ADMIN); "
                         "run as root or without --hosts")
    for tool in ("ip", "tc"):
        _run([tool, "-V"])


def namespaces():
    """The names of every network namespace on the machine."""
    out = _ip("netns", "list").stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale():
    """Remove the namespaces of runners that are gone (SIGKILLed: no finally ran)."""
    removed = []
    for name in namespaces():
        match = _OWNED.match(name)
        if match and not _pid_alive(int(match.group(1))):
            _delete(name)
            removed.append(name)
    return removed


def _delete(name):
    # A namespace lives on while a process is inside: stop what is left in ours first.
    pids = _ip("netns", "pids", name, check=False).stdout.split()
    for pid in pids:
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass
    _ip("netns", "delete", name, check=False)


class Network:
    def __init__(self, layout, run_id=None, bin_dir=None):
        self.layout = layout
        self.bin_dir = bin_dir  # where tandem-netdelay is (the services' bin directory)
        self.delayers = {}  # host -> (Popen of tandem-netdelay, its log path)
        self.prefix = f"{PREFIX}{run_id if run_id is not None else os.getpid()}-"
        self.created = []  # namespaces, in creation order
        self.port = {host.name: f"port{i}" for i, host in enumerate(layout.hosts)}
        self.netem = {}  # host -> the netem arguments in force
        self.down = set()  # hosts whose link is partitioned
        self._registered = False

    def namespace(self, host):
        return self.prefix + host

    @property
    def bridge(self):
        return self.prefix + BRIDGE

    def exec_prefix(self, host):
        """argv prefix that runs a program inside host's namespace."""
        return ["ip", "netns", "exec", self.namespace(host)]

    def create(self):
        if not self._registered:
            atexit.register(self.remove)
            self._registered = True
        prefix_len = self.layout.network.prefixlen
        bridge = self._add(self.bridge)
        _ip("-n", bridge, "link", "set", "lo", "up")
        _ip("-n", bridge, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0",
            "stp_state", "0", "forward_delay", "0")
        _ip("-n", bridge, "link", "set", "br0", "up")
        for host in self.layout.hosts:
            ns = self._add(self.namespace(host.name))
            port = self.port[host.name]
            _ip("link", "add", HOST_IFACE, "netns", ns, "type", "veth",
                "peer", "name", port, "netns", bridge)
            _ip("-n", bridge, "link", "set", port, "master", "br0")
            _ip("-n", bridge, "link", "set", port, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "addr", "add", f"{host.address}/{prefix_len}", "dev", HOST_IFACE)
            _ip("-n", ns, "link", "set", HOST_IFACE, "up")
            # DDS discovery multicast (239.255.0.1) leaves through eth0.
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", HOST_IFACE)

    def _add(self, name):
        _ip("netns", "add", name)
        self.created.append(name)
        return name

    def remove(self):
        """Delete every namespace this run created (idempotent)."""
        for host in list(self.delayers):
            self._stop_delayer(host)
        for name in reversed(self.created):
            _delete(name)
        self.created = []

    def leftovers(self):
        return [name for name in namespaces() if name.startswith(self.prefix)]

    # --------------------------------------------------------------- link faults

    def set_netem(self, host, delay_ms, jitter_ms=None, loss_pct=None, log_dir=None):
        """Delay (and jitter, loss) on host's link; returns what was done, for the record."""
        args = ["delay", f"{delay_ms}ms"]
        if jitter_ms:
            args.append(f"{jitter_ms}ms")
        if loss_pct:
            args += ["loss", f"{loss_pct}%"]
        ends = self._ends(host)
        first = _run(["tc", "-n", ends[0][0], "qdisc", "replace", "dev", ends[0][1], "root",
                      "netem", *args], check=False)
        if first.returncode != 0 and "qdisc kind is unknown" in first.stderr:
            return self._nfqueue_delay(host, delay_ms, jitter_ms, loss_pct, log_dir)
        if first.returncode != 0:
            raise RunFailure(f"tc netem on {host}: {first.stderr.strip()}")
        _run(["tc", "-n", ends[1][0], "qdisc", "replace", "dev", ends[1][1], "root", "netem",
              *args])
        self.netem[host] = args
        return f"tc netem {' '.join(args)} on both ends of {host}'s link"

    def _nfqueue_delay(self, host, delay_ms, jitter_ms, loss_pct, log_dir):
        program = os.path.join(self.bin_dir or "", "tandem-netdelay")
        if not os.access(program, os.X_OK):
            raise RunFailure(f"this kernel has no netem qdisc and {program} is missing: build "
                             f"the project (target tandem-netdelay)")
        ns = self.namespace(host)
        self._stop_delayer(host)
        argv = [*self.exec_prefix(host), program, "--queue", "0", "--delay-ms", str(delay_ms)]
        if jitter_ms:
            argv += ["--jitter-ms", str(jitter_ms)]
        if loss_pct:
            argv += ["--loss-pct", str(loss_pct)]
        log_path = os.path.join(log_dir or "/tmp", f"netdelay-{host}.log")
        with open(log_path, "a", encoding="utf-8") as log:
            delayer = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log,
                                       stderr=subprocess.STDOUT, start_new_session=True)
        self.delayers[host] = (delayer, log_path)
        # The queue must be bound before packets go to it (--queue-bypass only covers an
        # unbound queue, so nothing is lost meanwhile either way).
        time.sleep(0.2)
        if delayer.poll() is not None:
            raise RunFailure(f"tandem-netdelay for {host} exited at once; see {log_path}")
        for chain, flag in (("OUTPUT", "-o"), ("INPUT", "-i")):
            _run(["ip", "netns", "exec", ns, IPTABLES, "-w", "-I", chain, flag, HOST_IFACE,
                  "-j", "NFQUEUE", "--queue-num", "0", "--queue-bypass"])
        self.netem[host] = [*self.netem.get(host, []), "nfqueue"]
        detail = f"delay {delay_ms} ms" + (f" jitter {jitter_ms} ms" if jitter_ms else "") + (
            f" loss {loss_pct} %" if loss_pct else "")
        return (f"{detail} on {host}'s link, both directions, by NFQUEUE and tandem-netdelay "
                f"(this kernel has no netem qdisc)")

    def _stop_delayer(self, host):
        delayer, _ = self.delayers.pop(host, (None, None))
        if delayer is None:
            return
        # Rules first: a queue without its reader would otherwise be bypassed anyway.
        for chain, flag in (("OUTPUT", "-o"), ("INPUT", "-i")):
            _run(["ip", "netns", "exec", self.namespace(host), IPTABLES, "-w", "-D", chain,
                  flag, HOST_IFACE, "-j", "NFQUEUE", "--queue-num", "0", "--queue-bypass"],
                 check=False)
        delayer.terminate()
        try:
            delayer.wait(timeout=5)
        except subprocess.TimeoutExpired:
            delayer.kill()
            delayer.wait()

    def set_link(self, host, up):
        _ip("-n", self.bridge, "link", "set", self.port[host], "up" if up else "down")
        (self.down.discard if up else self.down.add)(host)

    def restore_links(self):
        for host in list(self.down):
            self.set_link(host, up=True)

    def qdiscs(self, host):
        """`tc qdisc show` of both ends of host's link (for tests and the log)."""
        return "\n".join(_run(["tc", "-n", ns, "qdisc", "show", "dev", dev]).stdout
                         for ns, dev in self._ends(host))

    def _ends(self, host):
        return [(self.namespace(host), HOST_IFACE), (self.bridge, self.port[host])]
