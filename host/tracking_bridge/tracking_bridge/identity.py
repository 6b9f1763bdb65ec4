"""Which robot a rigid body is: configured names ("Rigid Body 1", "Tracker0", "Tracker0/1" for
VRPN sensor 1) or NatNet streaming ids ("id:3") mapped to robot ids 0..65534."""
from __future__ import annotations

MAX_ROBOT_ID = 0xFFFE  # 0xFFFF means "no robot" on the bus


class BodyMap:
    """Immutable map body -> robot id. Invariant: robot ids unique and in 0..65534; a body is
    matched by name first, then by streaming id."""

    def __init__(self, mapping: dict[str, int]):
        self.by_name: dict[str, int] = {}
        self.by_id: dict[int, int] = {}
        seen: dict[int, str] = {}
        for key, robot in mapping.items():
            if isinstance(robot, bool) or not isinstance(robot, int) or not 0 <= robot <= MAX_ROBOT_ID:
                raise ValueError(f"body {key!r}: robot id must be an integer 0..{MAX_ROBOT_ID}, got {robot!r}")
            if robot in seen:
                raise ValueError(f"robot {robot} is mapped twice ({seen[robot]!r} and {key!r})")
            seen[robot] = key
            if key.startswith("id:"):
                try:
                    self.by_id[int(key[3:])] = robot
                except ValueError:
                    raise ValueError(f"body {key!r}: 'id:' must be followed by an integer") from None
            elif not key.strip():
                raise ValueError("empty rigid-body name in the body map")
            else:
                self.by_name[key] = robot

    def __len__(self) -> int:
        return len(self.by_name) + len(self.by_id)

    def robots(self) -> list[int]:
        return sorted([*self.by_name.values(), *self.by_id.values()])

    def resolve(self, name: str | None, body_id: int | None) -> int | None:
        if name is not None and name in self.by_name:
            return self.by_name[name]
        if body_id is not None:
            return self.by_id.get(body_id)
        return None

    def label(self, robot: int) -> str:
        for k, v in self.by_name.items():
            if v == robot:
                return k
        for k, v in self.by_id.items():
            if v == robot:
                return f"id:{k}"
        return "?"


def parse_body_flag(text: str) -> tuple[str, int]:
    """"NAME=ROBOT_ID" (the name may hold spaces and '='; the last '=' splits)."""
    name, sep, robot = text.rpartition("=")
    if not sep or not name:
        raise ValueError(f"--body wants NAME=ROBOT_ID, got {text!r}")
    try:
        return name, int(robot)
    except ValueError:
        raise ValueError(f"--body {text!r}: robot id {robot!r} is not an integer") from None
