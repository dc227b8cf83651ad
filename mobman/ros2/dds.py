"""ROS 2 topics over Eclipse Cyclone DDS: a participant, typed readers and writers with a configuration's QoS.

A ROS 2 node on the same domain sees these topics as its own (ROS 2's DDS middlewares interoperate over RTPS, and the
names and types follow ROS 2's mapping, :mod:`mobman.ros2.messages`): with ``RMW_IMPLEMENTATION=rmw_cyclonedds_cpp``
or the default ``rmw_fastrtps_cpp``, and ``ROS_DOMAIN_ID`` equal to the configuration's ``domain_id``.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from mobman.errors import DependencyError
from mobman.ros2.config import Ros2Config
from mobman.ros2.messages import TOPIC_PREFIX

T = TypeVar("T")


def _cyclonedds() -> Any:
    """The cyclonedds modules used here, or a DependencyError naming the extra."""
    try:
        return {name: importlib.import_module(f"cyclonedds.{name}") for name in ("domain", "topic", "pub", "sub",
                                                                               "core", "util")}  # fmt: skip
    except ImportError:
        raise DependencyError("ROS 2 topics need Eclipse Cyclone DDS: pip install 'mobman[ros2]'") from None


class Bus:
    """One DDS participant on the configuration's domain, making its readers and writers with its QoS."""

    def __init__(self, config: Ros2Config):
        self.dds = dds = _cyclonedds()
        core, util = dds["core"], dds["util"]
        policy = core.Policy
        reliability = (policy.Reliability.Reliable(util.duration(milliseconds=100)) if config.reliability == "reliable"
                       else policy.Reliability.BestEffort)  # fmt: skip
        self.qos = core.Qos(reliability, policy.History.KeepLast(config.depth), policy.Durability.Volatile)
        self.participant = dds["domain"].DomainParticipant(config.domain_id)

    def reader(self, topic: str, message: type[T]) -> Reader[T]:
        """A reader of ``topic`` (a ROS 2 name) carrying ``message``."""
        dds = self.dds
        dds_topic = dds["topic"].Topic(self.participant, TOPIC_PREFIX + topic.lstrip("/"), message)
        return Reader(dds["sub"].DataReader(self.participant, dds_topic, qos=self.qos), message, self)

    def writer(self, topic: str, message: type[T]) -> Any:
        """A writer of ``topic`` carrying ``message`` (``writer.write(msg)``)."""
        dds = self.dds
        dds_topic = dds["topic"].Topic(self.participant, TOPIC_PREFIX + topic.lstrip("/"), message)
        return dds["pub"].DataWriter(self.participant, dds_topic, qos=self.qos)

    def waiter(self, readers: list[Reader[Any]]) -> Callable[[float], None]:
        """``wait(timeout_s)``: until one of ``readers`` has a message not yet taken, or ``timeout_s`` [s] passed."""
        dds = self.dds
        core, duration = dds["core"], dds["util"].duration
        waitset = core.WaitSet(self.participant)
        mask = core.SampleState.NotRead | core.ViewState.Any | core.InstanceState.Any
        for reader in readers:
            waitset.attach(core.ReadCondition(reader.reader, mask))

        def wait(timeout_s: float) -> None:
            waitset.wait(duration(microseconds=max(1, int(timeout_s * 1e6))))

        return wait


class Reader(Generic[T]):
    """A topic's reader that keeps the latest message and when it arrived (monotonic clock [s])."""

    def __init__(self, reader: Any, message: type[T], bus: Bus):
        self.reader, self.message, self.bus = reader, message, bus
        self.latest: T | None = None
        self.received_s = -float("inf")
        self.count = 0

    def take(self) -> list[T]:
        """The messages that arrived since the last take (the latest kept), in order."""
        taken = [s for s in self.reader.take(N=64) if isinstance(s, self.message)]
        if taken:
            self.latest = taken[-1]
            self.received_s = time.monotonic()
            self.count += len(taken)
        return taken

    def age_s(self) -> float:
        """How long ago [s] the latest message arrived (infinite: none yet)."""
        return time.monotonic() - self.received_s
