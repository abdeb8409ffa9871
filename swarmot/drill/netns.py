"""Network namespaces for the drill (thin shell over `ip` and `nft`).

One scenario gets one private network::

    hub namespace:  br0 (bridge, no address) ── v1 ── v2 ── v3 ── atk     (veth ends)
                      │        │      │      │
    drone ns K:     eth0 = 10.231.S.K/24 (veth peer of vK), lo      (sitl + companion)
    attacker ns:    eth0 = 10.231.S.254/24                          (attacker)

Nothing of it lives in the root namespace: the veth pairs are created with both ends already in
their namespaces (`ip -n HUB link add vK type veth peer name eth0 netns DRONE`), the bridge sits
in the hub namespace, and no address of the drill subnet exists outside the drone and attacker
namespaces. Names are `swd<pid>s<slot>...` so concurrent drills never collide, and
`cleanup_leftovers()` removes those whose creating process is gone. Every network created is
registered for an `atexit` teardown as well as the caller's try/finally.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field

PREFIX = "swd"
_NAME = re.compile(rf"^{PREFIX}(\d+)s(\d+)(hub|d\d+|atk)$")
SUBNET_FIRST_OCTETS = "10.231"
ATTACKER_HOST = 254
DRONE_IF = "eth0"

CLONE_NEWNET = 0x40000000

_live: set[Network] = set()
_live_lock = threading.Lock()


SBIN_DIRS = ("/usr/sbin", "/sbin", "/usr/bin", "/bin")


def tool(name: str) -> str | None:
    """Absolute path of `name` (PATH first, then the sbin directories a non-login PATH may lack)."""
    found = shutil.which(name)
    if found:
        return found
    return next((f"{d}/{name}" for d in SBIN_DIRS if os.access(f"{d}/{name}", os.X_OK)), None)


def _ip() -> str:
    return tool("ip") or "ip"


def _nft() -> str:
    return tool("nft") or "nft"


class DrillEnvError(RuntimeError):
    """The machine cannot run the drill (not root, no `ip netns`, no `nft`): a clear message."""


def ip_cmd(*args: str, input: str | None = None, check: bool = True,
           timeout: float = 20.0) -> subprocess.CompletedProcess:
    try:
        proc = subprocess.run([_ip(), *args], input=input, capture_output=True, text=True, timeout=timeout)
    except FileNotFoundError:
        raise DrillEnvError("`ip` (iproute2) not found: run scripts/install-drill-deps.sh") from None
    except subprocess.TimeoutExpired:
        raise DrillEnvError(f"`ip {' '.join(args)}` timed out") from None
    if check and proc.returncode != 0:
        raise DrillEnvError(f"`ip {' '.join(args)}` failed: {proc.stderr.strip() or proc.returncode}")
    return proc


def preflight() -> None:
    """Raise DrillEnvError with a clear reason unless namespaces, veth, bridges and nft work here."""
    if os.geteuid() != 0:
        raise DrillEnvError("the drill needs root (it creates network namespaces); run it with sudo or as root in CI")
    for name, pkg in (("ip", "iproute2"), ("nft", "nftables")):
        if tool(name) is None:
            raise DrillEnvError(f"`{name}` not found (package {pkg}): run scripts/install-drill-deps.sh")
    probe = f"{PREFIX}{os.getpid()}s0hub"
    try:
        ip_cmd("netns", "add", probe)
    except DrillEnvError as exc:
        raise DrillEnvError(f"`ip netns` is unavailable here: {exc}") from None
    try:
        ip_cmd("-n", probe, "link", "add", "br0", "type", "bridge")
        proc = subprocess.run([_ip(), "netns", "exec", probe, _nft(), "list", "ruleset"], capture_output=True,
                              text=True, timeout=20)
        if proc.returncode != 0:
            raise DrillEnvError(f"nft does not work inside a namespace: {proc.stderr.strip()}")
    finally:
        ip_cmd("netns", "del", probe, check=False)


def list_namespaces() -> list[str]:
    proc = ip_cmd("netns", "list", check=False)
    return [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def delete_namespace(name: str) -> None:
    """Kill whatever still runs in `name`, then delete it."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        pids = [int(p) for p in ip_cmd("netns", "pids", name, check=False).stdout.split() if p.isdigit()]
        if not pids:
            break
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and any(_pid_alive(p) for p in pids):
            time.sleep(0.05)
    ip_cmd("netns", "del", name, check=False)


def cleanup_leftovers(*, everything: bool = False) -> tuple[list[str], list[str]]:
    """Delete drill namespaces whose creator is gone (all of ours if `everything`).

    Returns (deleted, kept): kept are those of another drill that is still running.
    """
    deleted, kept = [], []
    for name in list_namespaces():
        m = _NAME.match(name)
        if not m:
            continue
        owner = int(m.group(1))
        if not everything and owner != os.getpid() and _pid_alive(owner):
            kept.append(name)
            continue
        delete_namespace(name)
        deleted.append(name)
    return deleted, kept


@dataclass
class Network:
    """One scenario's hub, drone namespaces and optional attacker namespace."""

    slot: int  # 1..250: the third octet of the subnet
    drone_ids: tuple[int, ...]
    attacker: bool = False
    owner: int = field(default_factory=os.getpid)
    created: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not 1 <= self.slot <= 250:
            raise ValueError(f"network slot {self.slot} outside 1..250")
        if len(self.drone_ids) > 200:
            raise ValueError("the drill supports at most 200 drones")

    def __hash__(self) -> int:
        return id(self)

    # names and addresses
    def _name(self, role: str) -> str:
        return f"{PREFIX}{self.owner}s{self.slot}{role}"

    @property
    def hub(self) -> str:
        return self._name("hub")

    def drone_ns(self, drone: int) -> str:
        return self._name(f"d{drone}")

    @property
    def attacker_ns(self) -> str:
        return self._name("atk")

    def address(self, drone: int) -> str:
        return f"{SUBNET_FIRST_OCTETS}.{self.slot}.{self.drone_ids.index(drone) + 1}"

    @property
    def attacker_address(self) -> str:
        return f"{SUBNET_FIRST_OCTETS}.{self.slot}.{ATTACKER_HOST}"

    @property
    def broadcast(self) -> str:
        return f"{SUBNET_FIRST_OCTETS}.{self.slot}.255"

    # lifecycle
    def create(self) -> Network:
        with _live_lock:
            _live.add(self)
        hub = self.hub
        self._add_ns(hub)
        ip_cmd("-n", hub, "link", "add", "br0", "type", "bridge")
        ip_cmd("-n", hub, "link", "set", "br0", "up")
        members = [(f"v{i + 1}", self.drone_ns(d), self.address(d)) for i, d in enumerate(self.drone_ids)]
        if self.attacker:
            members.append(("atk", self.attacker_ns, self.attacker_address))
        for port, ns, addr in members:
            self._add_ns(ns)
            ip_cmd("-n", hub, "link", "add", port, "type", "veth", "peer", "name", DRONE_IF, "netns", ns)
            ip_cmd("-n", hub, "link", "set", port, "master", "br0", "up")
            ip_cmd("-n", ns, "addr", "add", f"{addr}/24", "broadcast", self.broadcast, "dev", DRONE_IF)
            ip_cmd("-n", ns, "link", "set", DRONE_IF, "up")
        return self

    def _add_ns(self, name: str) -> None:
        ip_cmd("netns", "add", name)
        self.created.append(name)
        ip_cmd("-n", name, "link", "set", "lo", "up")

    def destroy(self) -> None:
        for name in reversed(self.created):
            delete_namespace(name)
        self.created.clear()
        with _live_lock:
            _live.discard(self)

    # running things inside
    @staticmethod
    def exec_argv(ns: str, argv: list[str]) -> list[str]:
        return [_ip(), "netns", "exec", ns, *argv]

    def nft_apply(self, ns: str, text: str) -> None:
        proc = subprocess.run(self.exec_argv(ns, [_nft(), "-f", "-"]), input=text, capture_output=True,
                              text=True, timeout=20)
        if proc.returncode != 0:
            raise DrillEnvError(f"nft rules rejected in {ns}: {proc.stderr.strip()}")

    def nft_json(self, ns: str, table: str) -> str:
        proc = subprocess.run(self.exec_argv(ns, [_nft(), "-j", "list", "table", "ip", table]),
                              capture_output=True, text=True, timeout=20)
        if proc.returncode != 0:
            raise DrillEnvError(f"cannot read nft counters in {ns}: {proc.stderr.strip()}")
        return proc.stdout

    def read_file(self, ns: str, path: str) -> str:
        """A file as seen from inside `ns` (e.g. /proc/net/snmp, which is per namespace)."""
        proc = subprocess.run(self.exec_argv(ns, ["cat", path]), capture_output=True, text=True, timeout=20)
        return proc.stdout if proc.returncode == 0 else ""


def call_in_namespace(ns: str, fn, timeout: float = 10.0):
    """Run `fn()` on a fresh thread that first joined network namespace `ns` (setns(2)).

    Network namespaces are per thread, so the rest of the process stays where it is; the
    thread ends with `fn`. Used for the simulator's loopback control socket inside a drone
    namespace without starting a process. Raises what `fn` raised, or OSError.
    """
    result: dict = {}

    def target() -> None:
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            fd = os.open(f"/run/netns/{ns}", os.O_RDONLY | os.O_CLOEXEC)
            try:
                if libc.setns(fd, CLONE_NEWNET) != 0:
                    err = ctypes.get_errno()
                    raise OSError(err, f"setns into {ns}: {os.strerror(err)}")
            finally:
                os.close(fd)
            result["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            result["error"] = exc

    thread = threading.Thread(target=target, name=f"in-{ns}", daemon=True)
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        raise OSError(f"call in namespace {ns} timed out after {timeout:g} s")
    if "error" in result:
        raise result["error"]
    return result.get("value")


def _teardown_all() -> None:
    with _live_lock:
        nets = list(_live)
    for net in nets:
        try:
            net.destroy()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass


atexit.register(_teardown_all)


def is_root() -> bool:
    return os.geteuid() == 0
