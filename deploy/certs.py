"""Certificates and Zenoh configs for an authenticated, authorized bus: mutual TLS, and access
control on the router by certificate common name, default deny.

``python -m deploy certs --out DIR --robots amr1,amr2`` writes a CA, one key and certificate per
identity (``world``, ``workcell``, ``agent.<id>``, and ``hub`` for the harness's router) and one
Zenoh config per identity, ``DIR/<identity>.json5``. The router's config (``world.json5`` in the
three-terminal recipe, the hub's in ``deploy run``) carries the access-control lists: each
identity may publish only its own keys (an agent only its robot's command and report, the
workcell only subgoals, routes, tasks and TickDone, the world only states, scans, tracks and ticks)
and subscribe only to what it reads. Keys are EC P-256, valid 30 days, for ``localhost`` and
127.0.0.1.

    paths = make_certs(Path("runs/certs"), robots=["amr1"])   # -> {"world": ..., "agent.amr1": ...}
    conf = zenoh.Config.from_file("runs/certs/agent.amr1.json5")
"""

from __future__ import annotations

import argparse
import datetime
import ipaddress
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

from protocol import keys
from protocol.cli import EXIT_USAGE, NAME_RE

VALID_DAYS = 30
DEFAULT_ENDPOINT = "tls/localhost:7447"
ROUTER = "world"  # the router of the three-terminal recipe; the harness's hub is "hub"


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _write_key(key: ec.EllipticCurvePrivateKey, path: Path) -> None:
    path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))
    path.chmod(0o600)


def _cert(cn: str, key: ec.EllipticCurvePrivateKey, issuer: x509.Name, signer: ec.EllipticCurvePrivateKey,
          ca: bool, addresses: Sequence[str] = ("127.0.0.1",)) -> x509.Certificate:
    now = datetime.datetime.now(datetime.UTC)
    b = (x509.CertificateBuilder().subject_name(_name(cn)).issuer_name(issuer).public_key(key.public_key())
         .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=5))
         .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
         .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
    if not ca:
        names = [x509.DNSName("localhost"), *(x509.IPAddress(ipaddress.ip_address(a)) for a in addresses)]
        b = b.add_extension(x509.SubjectAlternativeName(names), critical=False)
    return b.sign(signer, hashes.SHA256())


def _rule(rid: str, flow: str, messages: Sequence[str], key_exprs: Sequence[str]) -> dict[str, Any]:
    return {"id": rid, "permission": "allow", "flows": [flow], "messages": list(messages), "key_exprs": list(key_exprs)}


def _grants(cell: str, robots: Sequence[str]) -> dict[str, tuple[list[str], list[str], str]]:
    """identity -> (keys it publishes, keys it reads, its liveliness token)."""
    def every(topic: str) -> str:
        return keys.robot_pattern(cell, "*", topic)

    tick, done, tracks = keys.sim_key(cell, "tick"), keys.sim_key(cell, "tick_done"), keys.sim_key(cell, "tracks")
    out = {
        "world": ([every("state"), every("sonar"), tracks, tick, keys.WORLD.heartbeat_key(cell)],
                  [every("cmd"), done], keys.WORLD.alive_key(cell)),
        "workcell": ([every("subgoal"), every("route"), every("task"), done, keys.WORKCELL.heartbeat_key(cell)],
                     [every("report"), tracks, tick], keys.WORKCELL.alive_key(cell)),
        "hub": ([], [keys.cell_pattern(cell)], keys.alive_key(cell, "harness", "hub")),  # records, sends nothing
    }
    for rid in robots:
        ident = keys.agent_identity(rid)
        mine = {topic: keys.robot_key(cell, rid, topic) for topic in keys.ROBOT_TOPICS}
        out[ident.name] = ([mine["cmd"], mine["report"], ident.heartbeat_key(cell)],
                           [mine["state"], mine["sonar"], mine["subgoal"], mine["route"], mine["task"], tick, done,
                            keys.WORKCELL.heartbeat_key(cell)],
                           ident.alive_key(cell))
    return out


def access_control(cell: str, robots: Sequence[str]) -> dict[str, Any]:
    """The router's ACL: default deny; per identity, its publications, subscriptions and token."""
    rules, subjects, policies = [], [], []
    alive_all = keys.alive_pattern(cell)
    for ident, (pubs, subs, token) in _grants(cell, robots).items():
        mine = [
            _rule(f"{ident} publishes", "ingress", ["put"], pubs),
            # who subscribes (with wildcards) to anything of the cell: without this its publishers
            # think nobody listens and send only their first sample
            _rule(f"{ident} hears of subscribers", "egress", ["declare_subscriber"],
                  [keys.cell_pattern(cell)] if pubs else []),
            _rule(f"{ident} subscribes", "ingress", ["declare_subscriber"], subs),
            _rule(f"{ident} receives", "egress", ["put"], subs),
            _rule(f"{ident} is alive", "ingress", ["liveliness_token"], [token]),
            _rule(f"{ident} watches liveliness", "ingress", ["declare_liveliness_subscriber", "liveliness_query"],
                  [alive_all]),
            _rule(f"{ident} sees liveliness", "egress", ["liveliness_token", "reply"], [alive_all]),
        ]
        mine = [r for r in mine if r["key_exprs"]]
        rules += mine
        subjects.append({"id": ident, "cert_common_names": [ident]})
        policies.append({"rules": [r["id"] for r in mine], "subjects": [ident]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def _tls(d: Path, ident: str, listen: bool) -> dict[str, Any]:
    role = "listen" if listen else "connect"
    return {"root_ca_certificate": str(d / "ca.pem"), "enable_mtls": True,
            f"{role}_private_key": str(d / f"{ident}.key"), f"{role}_certificate": str(d / f"{ident}.pem")}


def zenoh_config(d: Path, ident: str, endpoint: str, cell: str, robots: Sequence[str], router: bool) -> dict[str, Any]:
    """The Zenoh config of ``ident``: the router listens with the ACL, the others connect."""
    conf: dict[str, Any] = {"mode": "router" if router else "client", "scouting": {"multicast": {"enabled": False}, "delay": 0},
                            "transport": {"link": {"tls": _tls(d, ident, router)}}}
    if router:
        conf["listen"] = {"endpoints": [endpoint]}
        conf["access_control"] = access_control(cell, robots)
    else:
        conf["connect"] = {"endpoints": [endpoint]}
    return conf


def make_certs(out: Path, robots: Sequence[str], cell: str = "cell1", endpoint: str = DEFAULT_ENDPOINT,
               router: str = ROUTER, addresses: Sequence[str] = ("127.0.0.1",)) -> dict[str, Path]:
    """Write the CA, every identity's key and certificate and its Zenoh config into ``out``
    (certificates valid for ``localhost`` and ``addresses``, the router's IP addresses).

    Returns:
        identity -> its config file.

    Raises:
        ValueError: A robot id or the cell is not a safe name.
    """
    for n in [*robots, cell]:
        if not NAME_RE.match(n):
            raise ValueError(f"{n!r}: must be 1-64 of A-Z a-z 0-9 _ . -")
    out.mkdir(parents=True, exist_ok=True)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = _cert("fms-ca", ca_key, _name("fms-ca"), ca_key, ca=True)
    (out / "ca.pem").write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    configs = {}
    for ident in _grants(cell, robots):
        key = ec.generate_private_key(ec.SECP256R1())
        _write_key(key, out / f"{ident}.key")
        (out / f"{ident}.pem").write_bytes(_cert(ident, key, ca.subject, ca_key, ca=False, addresses=addresses).public_bytes(
            serialization.Encoding.PEM))
        path = out / f"{ident}.json5"
        path.write_text(json.dumps(zenoh_config(out, ident, endpoint, cell, robots, ident == router), indent=2))
        configs[ident] = path
    return configs


def add_certs_parser(sub: Any) -> None:
    c = sub.add_parser("certs", help="write a CA, per-identity certificates and Zenoh configs (mTLS + ACL)")
    c.add_argument("--out", type=Path, required=True, help="folder for ca.pem, <identity>.{key,pem,json5}")
    c.add_argument("--robots", default="amr1", help="comma-separated robot ids (default amr1)")
    c.add_argument("--cell", default="cell1", help="cell name in the keys the ACL grants")
    c.add_argument("--endpoint", default=DEFAULT_ENDPOINT, help="the router's TLS endpoint (default %(default)s)")
    c.add_argument("--address", action="append", default=[], metavar="IP",
                   help="an IP address of the router the certificates must name (repeatable; 127.0.0.1 always)")


def cmd_certs(args: argparse.Namespace) -> int:
    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    try:
        configs = make_certs(args.out, robots, args.cell, args.endpoint, addresses=["127.0.0.1", *args.address])
    except (ValueError, OSError) as exc:  # a bad name, a bad --address, an unwritable --out
        print(f"deploy certs: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote a CA and {len(configs)} identities to {args.out}: {', '.join(configs)}")
    print(f"  router (listens, access control): {configs[ROUTER]}; the others connect to {args.endpoint}")
    return 0
