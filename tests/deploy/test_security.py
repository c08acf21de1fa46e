"""An authenticated, authorized bus: mutual TLS and access control by certificate common name."""

from __future__ import annotations

import threading

import pytest
import zenoh

from deploy.certs import make_certs
from deploy.harness import free_port
from protocol import keys
from protocol.codec import encode
from protocol.messages import Subgoal, VelocityCommand


def _three_terminals(procs, certs: dict, out, attack: bool) -> bytes:
    world = procs.start("-m", "world_sim", "table1", "--zenoh-config", str(certs["world"]), "--out", str(out))
    for line in world.stdout:  # the router is listening once it says it is waiting
        if "waiting for" in line:
            break
    procs.start("-m", "robot_agent", "table1", "--zenoh-config", str(certs["agent.amr1"]))
    procs.start("-m", "workcell_server", "--cell-file", "table1", "--zenoh-config", str(certs["workcell"]))
    stop = threading.Event()
    sent = []
    if attack:  # amr2's certificate, amr1's keys: advice into the wall and a hard turn
        def forge() -> None:
            with zenoh.open(zenoh.Config.from_file(str(certs["agent.amr2"]))) as s:
                sg = Subgoal(sender="workcell", robot_id="amr1", x=9.0, y=0.1, advised_speed=0.3, valid_until=1e3)
                cmd = VelocityCommand(sender="agent.amr1", robot_id="amr1", tick=0, v=0.3, omega=1.7)
                for k in range(3000):  # bounded
                    if stop.is_set():
                        break
                    s.put(keys.robot_key("cell1", "amr1", "subgoal"), encode(sg))
                    s.put(keys.robot_key("cell1", "amr1", "cmd"), encode(cmd.model_copy(update={"tick": k // 10})))
                    sent.append(k)
        t = threading.Thread(target=forge)
        t.start()
    try:
        world.communicate(timeout=90)
    finally:
        stop.set()
        if attack:
            t.join(timeout=20)
    assert world.returncode == 0
    if attack:
        assert len(sent) > 100  # the attacker was connected and sending during the run
    return (out / "trajectory.csv").read_bytes()


def test_another_robots_certificate_cannot_steer_amr1(procs, tmp_path) -> None:
    certs = make_certs(tmp_path / "certs", ["amr1", "amr2"], endpoint=f"tls/localhost:{free_port()}")
    clean = _three_terminals(procs, certs, tmp_path / "clean", attack=False)
    for p in procs.procs:
        p.wait(timeout=20)
    attacked = _three_terminals(procs, certs, tmp_path / "attacked", attack=True)
    assert attacked == clean  # 0 of the forged messages reached the agent or the world


def test_a_client_without_a_certificate_cannot_connect(tmp_path) -> None:
    endpoint = f"tls/localhost:{free_port()}"
    certs = make_certs(tmp_path / "certs", ["amr1"], endpoint=endpoint)
    with zenoh.open(zenoh.Config.from_file(str(certs["world"]))):
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
        conf.insert_json5("transport/link/tls", f'{{"root_ca_certificate": "{tmp_path / "certs" / "ca.pem"}"}}')
        with pytest.raises(Exception, match="Unable to connect"):
            zenoh.open(conf)
        plain = zenoh.Config()
        plain.insert_json5("mode", '"client"')
        plain.insert_json5("scouting/multicast/enabled", "false")
        plain.insert_json5("connect/endpoints", f'["{endpoint.replace("tls/", "tcp/")}"]')
        with pytest.raises(Exception, match="Unable to connect"):
            zenoh.open(plain)


def test_certs_cli_writes_every_identity(tmp_path) -> None:
    from deploy.cli import main

    assert main(["certs", "--out", str(tmp_path / "c"), "--robots", "amr1,amr2"]) == 0
    names = {p.name for p in (tmp_path / "c").iterdir()}
    for ident in ("world", "workcell", "agent.amr1", "agent.amr2", "hub"):
        assert {f"{ident}.key", f"{ident}.pem", f"{ident}.json5"} <= names
    assert main(["certs", "--out", str(tmp_path / "d"), "--robots", "amr/1"]) == 2
