"""Several machines: the world (router) and the workcell in one network namespace, the agent in
another, over mutual TLS with access control, reaching the goal. The namespaces and their veth
pair are made here and removed at the end; skipped where namespaces are not permitted."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys

import pytest

from deploy.certs import make_certs

ROUTER_IP = "10.231.7.1"  # inside the test's own namespaces only
AGENT_IP = "10.231.7.2"


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)


@pytest.fixture
def two_hosts():
    tag = f"{os.getpid() % 100000}"
    a, b = f"fmsA{tag}", f"fmsB{tag}"
    if _ip("netns", "add", a).returncode != 0:
        pytest.skip("network namespaces are not permitted here (ip netns add failed)")
    try:
        steps = [("netns", "add", b), ("link", "add", f"va{tag}", "type", "veth", "peer", "name", f"vb{tag}"),
                 ("link", "set", f"va{tag}", "netns", a), ("link", "set", f"vb{tag}", "netns", b),
                 ("-n", a, "addr", "add", f"{ROUTER_IP}/24", "dev", f"va{tag}"),
                 ("-n", b, "addr", "add", f"{AGENT_IP}/24", "dev", f"vb{tag}"),
                 ("-n", a, "link", "set", f"va{tag}", "up"), ("-n", b, "link", "set", f"vb{tag}", "up"),
                 ("-n", a, "link", "set", "lo", "up"), ("-n", b, "link", "set", "lo", "up")]
        for s in steps:
            r = _ip(*s)
            if r.returncode != 0:
                pytest.skip(f"cannot build the test network ({' '.join(s)}: {r.stderr.strip()})")
        yield a, b
    finally:
        for ns in (a, b):
            _ip("netns", "del", ns)  # removes the veth pair with it


def test_world_and_workcell_on_one_host_the_agent_on_another(two_hosts, tmp_path) -> None:
    a, b = two_hosts
    certs = make_certs(tmp_path / "certs", ["amr1"], endpoint=f"tls/{ROUTER_IP}:7447", addresses=[ROUTER_IP])
    env = dict(os.environ, PYTHONUNBUFFERED="1")

    def start(ns: str, *argv: str) -> subprocess.Popen:
        return subprocess.Popen(["ip", "netns", "exec", ns, sys.executable, "-m", *argv], cwd=os.getcwd(), env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    procs = []
    try:
        world = start(a, "world_sim", "table1", "--zenoh-config", str(certs["world"]), "--out", str(tmp_path))
        procs.append(world)
        for line in world.stdout:
            if "waiting for" in line:
                break
        procs.append(start(a, "workcell_server", "--cell-file", "table1", "--zenoh-config", str(certs["workcell"])))
        procs.append(start(b, "robot_agent", "table1", "--zenoh-config", str(certs["agent.amr1"])))
        out, _ = world.communicate(timeout=90)
        assert world.returncode == 0, out  # reached, with the agent across the link
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            with contextlib.suppress(Exception):
                p.communicate(timeout=10)
