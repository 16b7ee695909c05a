"""A small ROS-shaped graph: nodes publish and subscribe by topic name, a scheduler runs them on
simulation time, each at its own rate.

Delivery is synchronous (a publish calls every subscriber's callback at once), and the scheduler
ticks nodes in a fixed order, so a run is deterministic: same seed, same numbers. Rates are turned
into whole numbers of physics steps, so sim time never drifts between nodes.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class Topic:
    """One topic: its message type, who publishes and subscribes, the last message and a count."""

    name: str
    msgtype: str
    publishers: list = field(default_factory=list)
    subscribers: list = field(default_factory=list)  # (node name, callback)
    last: object = None
    count: int = 0


class Graph:
    """Topics, a parameter server and the current sim time (what `rostopic` / `rosparam` see)."""

    def __init__(self, params: dict | None = None):
        self.topics: dict[str, Topic] = {}
        self.params = dict(params or {})
        self.time = 0.0
        self.listeners: list[Callable] = []  # fn(topic, msg, t): recorders

    def _topic(self, name: str, msgtype: str | None) -> Topic:
        if not name.startswith("/"):
            raise ValueError(f"topic {name!r}: names are absolute, e.g. /cmd_vel")
        topic = self.topics.get(name)
        if topic is None:
            topic = self.topics[name] = Topic(name, msgtype or "")
        elif msgtype and topic.msgtype and topic.msgtype != msgtype:
            raise TypeError(f"topic {name} carries {topic.msgtype}, not {msgtype}")
        elif msgtype:
            topic.msgtype = msgtype
        return topic

    def advertise(self, name: str, msgtype: str, node: str = "") -> None:
        self._topic(name, msgtype).publishers.append(node)

    def subscribe(self, name: str, callback: Callable, msgtype: str | None = None, node: str = "") -> None:
        self._topic(name, msgtype).subscribers.append((node, callback))

    def publish(self, name: str, msg) -> None:
        topic = self._topic(name, msg.__msgtype__)
        topic.last, topic.count = msg, topic.count + 1
        for listener in self.listeners:
            listener(name, msg, self.time)
        for _, callback in list(topic.subscribers):
            callback(msg)

    def topic_types(self) -> dict[str, str]:
        """{topic: message type}, like `rostopic list -v`."""
        return {name: t.msgtype for name, t in sorted(self.topics.items())}

    def info(self, name: str) -> dict:
        """What `rostopic info` says: type, publishers, subscribers, messages so far."""
        t = self.topics[name]
        return {"type": t.msgtype, "publishers": list(t.publishers),
                "subscribers": [n for n, _ in t.subscribers], "count": t.count}

    def get_param(self, name: str, default=None):
        return self.params.get(name, default)


class Node:
    """A node: `setup()` declares its topics; `tick(t)` runs at `rate` Hz (None: callbacks only)."""

    name = "node"
    rate: float | None = None

    def __init__(self, name: str | None = None, rate: float | None = None):
        if name is not None:
            self.name = name
        if rate is not None:
            self.rate = rate
        self.graph: Graph | None = None

    def connect(self, graph: Graph) -> "Node":
        self.graph = graph
        self.setup()
        return self

    def setup(self) -> None:
        """Declare publications and subscriptions (override)."""

    def tick(self, t: float) -> None:
        """Periodic work at `rate` (override)."""

    @property
    def now(self) -> float:
        return self.graph.time

    def advertise(self, topic: str, msgtype: str) -> None:
        self.graph.advertise(topic, msgtype, self.name)

    def subscribe(self, topic: str, callback: Callable, msgtype: str | None = None) -> None:
        self.graph.subscribe(topic, callback, msgtype, self.name)

    def publish(self, topic: str, msg) -> None:
        self.graph.publish(topic, msg)


class Scheduler:
    """Runs nodes on the simulator's clock: the k-th tick of a node at `rate` Hz falls on physics step
    start + round(k / (rate dt)), so each node keeps its exact mean rate (30 Hz on a 2 ms step is
    16 or 17 steps apart), with at most one step of jitter.

    `clock` is anything with `timestep` (s) and `step_n(n)` (advance n physics steps), e.g.
    `hw2lib.sim.TurtleBotSim`. At each instant, due nodes tick in the order they were added.
    """

    def __init__(self, clock, graph: Graph | None = None):
        self.clock = clock
        self.graph = graph or Graph()
        self.nodes: list[Node] = []
        self.period_steps: list[float] = []
        self.first_step: list[int] = []
        self.ticks: list[int] = []
        self.next_step: list[int] = []
        self.step = 0

    def add(self, node: Node) -> Node:
        """Connect `node` and schedule it at `node.rate` Hz: None or 0 means callbacks only (no ticks);
        a negative, non-finite or faster-than-the-physics-step rate is a ValueError."""
        rate = node.rate
        if rate is not None and rate != 0:
            if not math.isfinite(rate) or rate < 0:
                raise ValueError(f"node {node.name!r}: rate {rate} Hz; expected a rate > 0 Hz (None or 0: no ticks)")
            if rate * self.clock.timestep > 1.0 + 1e-9:
                raise ValueError(f"node {node.name!r}: rate {rate} Hz is faster than the physics step "
                                 f"({1 / self.clock.timestep:g} Hz)")
        node.connect(self.graph)
        self.nodes.append(node)
        self.period_steps.append(1.0 / (rate * self.clock.timestep) if rate else 0.0)
        self.first_step.append(self.step)
        self.ticks.append(0)
        self.next_step.append(self.step)
        return node

    def node(self, name: str) -> Node:
        return next(n for n in self.nodes if n.name == name)

    def run(self, seconds: float, until: Callable[[], bool] | None = None) -> float:
        """Run `seconds` of sim time, or until `until()` is true after an instant; returns the sim time.

        The interval is half-open: nodes due at its start tick, those due at its end tick at the start of
        the next `run`, so run(1) twice is exactly run(2).
        """
        end = self.step + int(round(seconds / self.clock.timestep))
        periodic = [i for i, p in enumerate(self.period_steps) if p]
        while self.step < end:
            self.graph.time = self.step * self.clock.timestep
            for i in periodic:
                if self.next_step[i] == self.step:
                    self.nodes[i].tick(self.graph.time)
                    self.ticks[i] += 1
                    self.next_step[i] = self.first_step[i] + int(round(self.ticks[i] * self.period_steps[i]))
            if until is not None and until():
                break
            target = min([self.next_step[i] for i in periodic] + [end])
            self.clock.step_n(target - self.step)
            self.step = target
        self.graph.time = self.step * self.clock.timestep  # messages published between runs carry this time
        return self.graph.time
