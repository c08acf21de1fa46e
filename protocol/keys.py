"""Key expressions of the bus, built and parsed here and nowhere else.

Layout (``<cell>`` is the workcell name, ``<id>`` a robot id)::

    fms/<cell>/robot/<id>/{state,sonar,cmd,report,subgoal,route,task}
    fms/<cell>/sim/{tick,tick_done,tracks}     (tracks: every moving obstacle of a tick)
    fms/<cell>/heartbeat/<role>/<id>
    fms/<cell>/alive/<role>/<id>        (liveliness tokens)

The identities of the processes (``world``, ``workcell``, ``agent.<robot id>``) are defined here
too: they are the sender of every message, the liveliness token and the heartbeat key.

    key = robot_key("cell1", "amr1", "state")   # 'fms/cell1/robot/amr1/state'
    agent_identity("amr1").alive_key("cell1")   # 'fms/cell1/alive/agent/amr1'
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

ROOT = "fms"
ROBOT_TOPICS = ("state", "sonar", "cmd", "report", "subgoal", "route", "task")
SIM_TOPICS = ("tick", "tick_done", "tracks")
ROLES = ("world", "agent", "workcell", "harness")
_CHUNK = re.compile(r"^[A-Za-z0-9_.-]+$")

RobotTopic = Literal["state", "sonar", "cmd", "report", "subgoal", "route", "task"]


def _chunk(name: str, what: str) -> str:
    if not _CHUNK.match(name):
        raise ValueError(f"{what} {name!r} must match [A-Za-z0-9_.-]+ (no '/', '*', '$' or spaces)")
    return name


def robot_key(cell: str, robot_id: str, topic: RobotTopic) -> str:
    """Key of one robot topic."""
    if topic not in ROBOT_TOPICS:
        raise ValueError(f"robot topic {topic!r} is not one of {ROBOT_TOPICS}")
    return f"{ROOT}/{_chunk(cell, 'cell')}/robot/{_chunk(robot_id, 'robot id')}/{topic}"


def sim_key(cell: str, topic: Literal["tick", "tick_done", "tracks"]) -> str:
    """Key of a simulation-control topic."""
    if topic not in SIM_TOPICS:
        raise ValueError(f"sim topic {topic!r} is not one of {SIM_TOPICS}")
    return f"{ROOT}/{_chunk(cell, 'cell')}/sim/{topic}"


def heartbeat_key(cell: str, role: str, node_id: str) -> str:
    """Key a process publishes its heartbeat on."""
    return f"{ROOT}/{_chunk(cell, 'cell')}/heartbeat/{_role(role)}/{_chunk(node_id, 'node id')}"


def alive_key(cell: str, role: str, node_id: str) -> str:
    """Liveliness token key of one process."""
    return f"{ROOT}/{_chunk(cell, 'cell')}/alive/{_role(role)}/{_chunk(node_id, 'node id')}"


def alive_pattern(cell: str) -> str:
    """Selector matching every liveliness token of a cell."""
    return f"{ROOT}/{_chunk(cell, 'cell')}/alive/**"


def robot_pattern(cell: str, robot_id: str = "*", topic: str = "*") -> str:
    """Selector over robot topics (wildcards allowed)."""
    return f"{ROOT}/{_chunk(cell, 'cell')}/robot/{robot_id}/{topic}"


def cell_pattern(cell: str) -> str:
    """Selector matching everything of a cell."""
    return f"{ROOT}/{_chunk(cell, 'cell')}/**"


@dataclass(frozen=True)
class Identity:
    """Who a process is on the bus: its role and id; ``name`` is the sender of its messages."""

    role: Literal["world", "agent", "workcell", "harness"]
    node_id: str

    @property
    def name(self) -> str:
        """``world``, ``workcell`` or ``agent.<robot id>``."""
        return f"agent.{self.node_id}" if self.role == "agent" else self.node_id

    def alive_key(self, cell: str) -> str:
        """Key of this process's liveliness token."""
        return alive_key(cell, self.role, self.node_id)

    def heartbeat_key(self, cell: str) -> str:
        """Key this process publishes its heartbeats on."""
        return heartbeat_key(cell, self.role, self.node_id)


WORLD = Identity("world", "world")
WORKCELL = Identity("workcell", "workcell")


def agent_identity(robot_id: str) -> Identity:
    """The onboard computer of robot ``robot_id``."""
    return Identity("agent", _chunk(robot_id, "robot id"))


def _role(role: str) -> str:
    if role not in ROLES:
        raise ValueError(f"role {role!r} is not one of {ROLES}")
    return role


@dataclass(frozen=True)
class ParsedKey:
    """A key split into its parts; ``entity`` is the robot/node id, or '' for sim keys."""

    cell: str
    kind: Literal["robot", "sim", "heartbeat", "alive"]
    entity: str
    topic: str
    role: str = ""


def parse_key(key: str) -> ParsedKey:
    """Split a key built by this module; raises ``ValueError`` on anything else."""
    parts = str(key).split("/")
    if len(parts) < 4 or parts[0] != ROOT:
        raise ValueError(f"key {key!r} is not under '{ROOT}/<cell>/'")
    cell, kind, rest = parts[1], parts[2], parts[3:]
    if kind == "robot" and len(rest) == 2 and rest[1] in ROBOT_TOPICS:
        return ParsedKey(cell, "robot", rest[0], rest[1])
    if kind == "sim" and len(rest) == 1 and rest[0] in SIM_TOPICS:
        return ParsedKey(cell, "sim", "", rest[0])
    if kind in ("heartbeat", "alive") and len(rest) == 2 and rest[0] in ROLES:
        return ParsedKey(cell, kind, rest[1], kind, role=rest[0])
    raise ValueError(f"key {key!r} does not name a known topic")
