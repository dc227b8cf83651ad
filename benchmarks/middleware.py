"""Message latency of ROS 2's middlewares between two processes on loopback: Eclipse Cyclone DDS and Zenoh.

A robot and its controller, each a process of its own: the "robot" (process A) publishes a TIAGo
``sensor_msgs/JointState`` (10 joints) at a fixed rate (default 100 Hz); the "controller" (process B) answers each
state at once with a ``geometry_msgs/TwistStamped`` on another topic, whose header carries the state's stamp back.
The stamp is ``time.monotonic_ns()`` (CLOCK_MONOTONIC, one clock for every process of the machine), taken just
before the message is serialized and sent. Measured, in microseconds:

* **one way** (A -> B): B's clock when it holds the deserialized state minus the state's stamp;
* **round trip** (A -> B -> A): A's clock when it holds the deserialized answer minus the same stamp,

as p50, p99 and max over the timed part, plus the messages sent, received and lost, and each process's CPU time
per message (``time.process_time()``, every thread of the process, the middleware's own included), over the timed
part only. A warm-up (default 1 s, and until a first answer came back) after discovery is not counted.

The payloads are ``mobman.ros2.messages``' IdlStructs, the DDS types a ROS 2 node puts on the wire:

* **Cyclone DDS** (``cyclonedds``): topics ``rt/joint_states`` and ``rt/cmd_vel`` (ROS 2's names), reliable,
  keep-last 10, volatile (ROS 2's default profile), domain 42 by default, loopback only (unicast discovery to
  127.0.0.1, no multicast). Two ways of waiting for data are measured: a WaitSet with a ReadCondition, the
  waiting thread taking and answering (``cyclonedds``), and an ``on_data_available`` listener, called on
  Cyclone's receive thread (``cyclonedds-listener``).
* **Zenoh** (``eclipse-zenoh``): the same CDR bytes (``IdlStruct.serialize()``) on ``0/joint_states`` and
  ``0/cmd_vel``, peer mode, A listening on ``tcp/127.0.0.1:PORT`` and B connecting to it, multicast and gossip
  scouting off, shared memory off; subscriber callbacks.

Usage::

    python benchmarks/middleware.py [--seconds S] [--rate HZ] [--json FILE] [--only cyclonedds,zenoh]

Each measurement starts its two processes (this script, ``--role robot`` and ``--role controller``) with
``subprocess``; every wait has a timeout, and a missing package skips its rows with a one-line message.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import importlib.util
import json
import math
import os
import platform
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: TIAGo's 10 joints as its ros2_control joint_state_broadcaster names them (wheels, torso, arm).
TIAGO_JOINTS: tuple[str, ...] = (
    "wheel_right_joint",
    "wheel_left_joint",
    "torso_lift_joint",
    *(f"arm_{i}_joint" for i in range(1, 8)),
)

#: The measured variants: name -> (middleware, how the receiving side waits for data).
VARIANTS: dict[str, tuple[str, str]] = {
    "cyclonedds": ("cyclonedds", "waitset"),
    "cyclonedds-listener": ("cyclonedds", "listener"),
    "zenoh": ("zenoh", "callback"),
}

#: The pip package of each middleware's Python module.
PIP_NAMES: dict[str, str] = {"cyclonedds": "cyclonedds", "zenoh": "eclipse-zenoh"}

STATE_TOPIC = "joint_states"
COMMAND_TOPIC = "cmd_vel"
END_FRAME = "end"  # frame_id of the JointState that tells the controller to stop (not timed, not answered)
NS = 1_000_000_000


def cyclonedds_config(interface: str = "lo") -> str:
    """Cyclone DDS's configuration for one machine: the loopback interface, unicast discovery to 127.0.0.1.

    Args:
        interface: The network interface to use.

    Returns:
        The XML, as ``CYCLONEDDS_URI`` takes it.
    """
    return (
        '<CycloneDDS><Domain Id="any">'
        f'<General><Interfaces><NetworkInterface name="{interface}"/></Interfaces>'
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
        '<Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
        "</Domain></CycloneDDS>"
    )


# ----------------------------------------------------------------------------------------------------------------
# Messages


def _stamp_ns(stamp: Any) -> int:
    """Nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * NS + stamp.nanosec


def joint_state(seq: int, frame_id: str = "") -> Any:
    """A TIAGo JointState stamped now (CLOCK_MONOTONIC), with positions, velocities and efforts of 10 joints.

    Args:
        seq: The message's index (it only moves the numbers).
        frame_id: The header's frame (``END_FRAME`` for the stop message).

    Returns:
        The ``mobman.ros2.messages.JointState``.
    """
    from mobman.ros2.messages import Header, JointState, Time

    phase = 0.01 * seq
    n = len(TIAGO_JOINTS)
    position = [math.sin(phase + 0.1 * i) for i in range(n)]
    velocity = [math.cos(phase + 0.1 * i) for i in range(n)]
    effort = [0.5 * p for p in position]
    now = time.monotonic_ns()
    header = Header(stamp=Time(sec=now // NS, nanosec=now % NS), frame_id=frame_id)
    return JointState(header=header, name=list(TIAGO_JOINTS), position=position, velocity=velocity, effort=effort)


def command_for(state: Any) -> Any:
    """The controller's answer to a JointState: a TwistStamped whose header is the state's (its stamp comes back).

    Args:
        state: The received ``JointState``.

    Returns:
        The ``mobman.ros2.messages.TwistStamped``.
    """
    from mobman.ros2.messages import Header, Twist, TwistStamped, Vector3

    v = state.velocity
    header = Header(stamp=state.header.stamp, frame_id="base_footprint")
    twist = Twist(linear=Vector3(x=0.1 * (v[0] + v[1])), angular=Vector3(z=v[0] - v[1]))
    return TwistStamped(header=header, twist=twist)


# ----------------------------------------------------------------------------------------------------------------
# The two roles, over a middleware-neutral link


class Link:
    """One process's end of the two topics: it publishes on one and is told of the samples of the other.

    Subclasses call ``self.on_message(msg)`` for each received message (deserialized).

    Args:
        on_message: Called with each received message, at once, on whatever thread received it.
    """

    def __init__(self, on_message: Callable[[Any], None]) -> None:
        self.on_message = on_message

    def publish(self, msg: Any) -> None:
        """Send a message on the outgoing topic."""
        raise NotImplementedError

    def matched(self) -> bool:
        """Whether the peer's endpoints are known (the outgoing topic has a reader, the incoming one a writer)."""
        raise NotImplementedError

    def idle_until(self, t_ns: int) -> None:
        """Receive (handlers run) until CLOCK_MONOTONIC reaches ``t_ns``."""
        delay = t_ns - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay / NS)

    def close(self) -> None:
        """Flush what was sent and release the middleware's resources."""


class CycloneLink(Link):
    """Cyclone DDS: a DataWriter and a DataReader, reliable keep-last 10, woken by a WaitSet or by a listener.

    Args:
        on_message: Handler of received messages.
        domain: DDS domain id.
        out_type: IdlStruct class published.
        in_type: IdlStruct class received.
        out_topic: ROS name of the published topic (``rt/`` is put before it).
        in_topic: ROS name of the received topic.
        wait: ``"waitset"`` (``idle_until`` waits on a WaitSet and takes) or ``"listener"``
            (``on_data_available`` takes, on Cyclone's receive thread).
    """

    def __init__(
        self,
        on_message: Callable[[Any], None],
        domain: int,
        out_type: type,
        in_type: type,
        out_topic: str,
        in_topic: str,
        wait: str,
    ) -> None:
        from cyclonedds.core import InstanceState, Listener, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
        from cyclonedds.domain import DomainParticipant
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic
        from cyclonedds.util import duration

        from mobman.ros2.messages import TOPIC_PREFIX

        super().__init__(on_message)
        qos = Qos(
            Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
            Policy.History.KeepLast(10),
            Policy.Durability.Volatile,
        )
        self.participant = DomainParticipant(domain)
        self.writer = DataWriter(self.participant, Topic(self.participant, TOPIC_PREFIX + out_topic, out_type), qos=qos)
        self.wait = wait
        listener = Listener(on_data_available=self._take) if wait == "listener" else None
        in_t = Topic(self.participant, TOPIC_PREFIX + in_topic, in_type)
        self.reader = DataReader(self.participant, in_t, qos=qos, listener=listener)
        self.condition = ReadCondition(self.reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self.waitset = WaitSet(self.participant)
        self.waitset.attach(self.condition)

    def _take(self, _reader: Any = None) -> None:
        for sample in self.reader.take(N=64):
            if getattr(sample, "header", None) is not None:  # not an InvalidSample (instance state change)
                self.on_message(sample)

    def publish(self, msg: Any) -> None:
        """Write a sample."""
        self.writer.write(msg)

    def matched(self) -> bool:
        """Whether the writer has a matched reader and the reader a matched writer."""
        return (
            self.writer.get_publication_matched_status().current_count > 0
            and self.reader.get_subscription_matched_status().current_count > 0
        )

    def idle_until(self, t_ns: int) -> None:
        """Wait on the WaitSet and take what comes until ``t_ns`` (listener: sleep; the listener takes)."""
        if self.wait == "listener":
            super().idle_until(t_ns)
            return
        while (delay := t_ns - time.monotonic_ns()) > 0:
            if self.waitset.wait(delay):
                self._take()

    def close(self) -> None:
        """Wait (up to 1 s) until the readers acknowledged what was written."""
        from cyclonedds.util import duration

        try:
            self.writer.wait_for_acks(duration(seconds=1))
        except AttributeError:  # cyclonedds 11.0.1 raises this on a time-out (``Exception.DDS_RETCODE_TIMEOUT``)
            pass


class ZenohLink(Link):
    """Zenoh: a publisher and a callback subscriber of CDR bytes, in peer mode over TCP on loopback.

    Args:
        on_message: Handler of received messages.
        port: TCP port on 127.0.0.1 that one side listens on and the other connects to.
        listen: Whether this side listens (else it connects).
        out_type: IdlStruct class published (its ``serialize()`` bytes).
        in_type: IdlStruct class received.
        out_key: Key expression published.
        in_key: Key expression subscribed.
        express: Zenoh's ``express`` flag (send at once, no batching).
    """

    def __init__(
        self,
        on_message: Callable[[Any], None],
        port: int,
        listen: bool,
        out_type: type,
        in_type: type,
        out_key: str,
        in_key: str,
        express: bool,
    ) -> None:
        import zenoh

        super().__init__(on_message)
        self.in_type = in_type
        config = zenoh.Config()
        config.insert_json5("mode", '"peer"')
        endpoint = json.dumps([f"tcp/127.0.0.1:{port}"])
        config.insert_json5("listen/endpoints", endpoint if listen else "[]")
        config.insert_json5("connect/endpoints", "[]" if listen else endpoint)
        config.insert_json5("scouting/multicast/enabled", "false")
        config.insert_json5("scouting/gossip/enabled", "false")
        config.insert_json5("transport/shared_memory/enabled", "false")
        self.session = zenoh.open(config)
        self.publisher = self.session.declare_publisher(out_key, express=express)
        self.subscriber = self.session.declare_subscriber(in_key, self._receive)

    def _receive(self, sample: Any) -> None:
        self.on_message(self.in_type.deserialize(sample.payload.to_bytes()))

    def publish(self, msg: Any) -> None:
        """Put the message's CDR bytes."""
        self.publisher.put(msg.serialize())

    def matched(self) -> bool:
        """Whether the publisher has a matching subscriber (Zenoh tells nothing of the subscriber's side)."""
        return bool(self.publisher.matching_status.matching)

    def close(self) -> None:
        """Undeclare and close the session."""
        time.sleep(0.2)
        self.subscriber.undeclare()
        self.publisher.undeclare()
        self.session.close()


def make_link(args: argparse.Namespace, on_message: Callable[[Any], None]) -> Link:
    """The link of this process's role for ``args.variant``.

    Args:
        args: The child's command line (role, variant, domain, port, ...).
        on_message: Handler of received messages.

    Returns:
        A ``CycloneLink`` or a ``ZenohLink``.
    """
    from mobman.ros2.messages import JointState, TwistStamped

    middleware, wait = VARIANTS[args.variant]
    robot = args.role == "robot"
    out_type, in_type = (JointState, TwistStamped) if robot else (TwistStamped, JointState)
    out_topic, in_topic = (STATE_TOPIC, COMMAND_TOPIC) if robot else (COMMAND_TOPIC, STATE_TOPIC)
    if middleware == "cyclonedds":
        return CycloneLink(on_message, args.domain, out_type, in_type, out_topic, in_topic, wait)
    return ZenohLink(
        on_message, args.port, robot, out_type, in_type, f"0/{out_topic}", f"0/{in_topic}", args.zenoh_express
    )


def run_robot(args: argparse.Namespace) -> dict[str, Any]:
    """Process A: wait for discovery, warm up, publish JointStates at the rate, record the answers' round trips.

    Args:
        args: The child's command line.

    Returns:
        Stamps of the timed part, (stamp, round trip) of every answer [ns], CPU time of the timed part [s].
    """
    replies: list[tuple[int, int]] = []
    lock = threading.Lock()

    def on_answer(msg: Any) -> None:
        now = time.monotonic_ns()
        stamp = _stamp_ns(msg.header.stamp)
        with lock:
            replies.append((stamp, now - stamp))

    link = make_link(args, on_answer)
    t0 = time.monotonic()
    deadline = t0 + args.discovery_timeout
    while not link.matched():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no peer discovered in {args.discovery_timeout} s")
        time.sleep(0.01)
    discovery_s = time.monotonic() - t0

    period = round(NS / args.rate)
    n_timed = max(1, round(args.seconds * args.rate))
    seq = 0
    t_next = time.monotonic_ns()
    warm_end = t_next + round(args.warmup * NS)
    sent: list[int] = []
    cpu_start = cpu_end = 0.0
    timed = False
    while True:
        link.idle_until(t_next)
        if not timed and time.monotonic_ns() >= warm_end:
            with lock:
                answered = bool(replies)
            if answered:
                timed = True
                cpu_start = time.process_time()
            elif time.monotonic() > deadline + args.warmup:
                raise TimeoutError("no answer came back during the warm-up")
        msg = joint_state(seq)
        link.publish(msg)
        seq += 1
        if timed:
            sent.append(_stamp_ns(msg.header.stamp))
            if len(sent) == n_timed:
                cpu_end = time.process_time()
                break
        t_next += period
        now = time.monotonic_ns()
        if t_next < now:  # fell behind by more than a period: start again from now
            t_next = now
    link.idle_until(time.monotonic_ns() + round(max(0.5, 2.0 / args.rate) * NS))  # the last answers
    link.publish(joint_state(seq, END_FRAME))
    link.close()
    with lock:
        rows = list(replies)
    return {
        "sent": sent,
        "warmup_sent": seq - len(sent),
        "replies": rows,
        "cpu_s": cpu_end - cpu_start,
        "discovery_s": discovery_s,
    }


def run_controller(args: argparse.Namespace) -> dict[str, Any]:
    """Process B: answer each JointState at once with a TwistStamped; record the one-way latencies.

    Args:
        args: The child's command line.

    Returns:
        (stamp, one-way latency [ns], CPU time [s] after answering) of every state received.
    """
    rows: list[tuple[int, int, float]] = []
    done = threading.Event()
    link: Link | None = None

    def on_state(msg: Any) -> None:
        now = time.monotonic_ns()
        if msg.header.frame_id == END_FRAME:
            done.set()
            return
        stamp = _stamp_ns(msg.header.stamp)
        if link is not None:
            link.publish(command_for(msg))
        rows.append((stamp, now - stamp, time.process_time()))

    link = make_link(args, on_state)
    deadline = time.monotonic() + args.discovery_timeout + 2 * args.warmup + args.seconds + 10.0
    while not done.is_set() and time.monotonic() < deadline:
        if isinstance(link, CycloneLink) and link.wait == "waitset":
            link.idle_until(time.monotonic_ns() + NS // 10)
        else:
            done.wait(0.1)
    link.close()
    return {"received": rows, "ended": done.is_set()}


# ----------------------------------------------------------------------------------------------------------------
# The parent: two processes per variant, statistics, table


def percentile(values: Sequence[float], q: float) -> float:
    """The q-th percentile (0..100) of ``values``, linear between order statistics (NumPy's default).

    Args:
        values: The sample (not empty).
        q: Percent.

    Returns:
        The percentile.
    """
    s = sorted(values)
    pos = (len(s) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def _summary_us(latencies_ns: Sequence[int]) -> dict[str, float | None]:
    if not latencies_ns:
        return {"p50_us": None, "p99_us": None, "max_us": None}
    us = [v / 1000.0 for v in latencies_ns]
    return {"p50_us": percentile(us, 50), "p99_us": percentile(us, 99), "max_us": max(us)}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _child(role: str, variant: str, args: argparse.Namespace, port: int, out: Path, log: Path) -> subprocess.Popen:
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--role",
        role,
        "--variant",
        variant,
        "--seconds",
        str(args.seconds),
        "--rate",
        str(args.rate),
        "--warmup",
        str(args.warmup),
        "--domain",
        str(args.domain),
        "--port",
        str(port),
        "--discovery-timeout",
        str(args.discovery_timeout),
        "--result",
        str(out),
    ]
    if args.zenoh_express:
        cmd.append("--zenoh-express")
    env = dict(os.environ, CYCLONEDDS_URI=cyclonedds_config())
    with log.open("w") as f:
        return subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, cwd=ROOT)


def _last_line(log: Path) -> str:
    lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
    return lines[-1] if lines else "no output"


def measure(variant: str, args: argparse.Namespace) -> dict[str, Any]:
    """Run one variant's robot and controller processes and reduce their records.

    Args:
        variant: A key of ``VARIANTS``.
        args: The parent's command line.

    Returns:
        The variant's numbers (``error`` set if a process failed or timed out).
    """
    port = _free_port()
    timeout = args.discovery_timeout + 2 * args.warmup + args.seconds + 20.0
    with tempfile.TemporaryDirectory(prefix="mobman-mw-") as tmp:
        d = Path(tmp)
        ctrl = _child("controller", variant, args, port, d / "controller.json", d / "controller.log")
        time.sleep(0.3)  # Zenoh: the controller connects to the robot's port, and retries if it is not open yet
        robot = _child("robot", variant, args, port, d / "robot.json", d / "robot.log")
        end = time.monotonic() + timeout
        errors = []
        for name, proc in (("robot", robot), ("controller", ctrl)):
            try:
                rc = proc.wait(timeout=max(1.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
                errors.append(f"{name} timed out after {timeout:.0f} s")
                continue
            if rc != 0:
                errors.append(f"{name} exited with {rc}: {_last_line(d / (name + '.log'))}")
        if errors:
            return {"error": "; ".join(errors)}
        a = json.loads((d / "robot.json").read_text())
        b = json.loads((d / "controller.json").read_text())

    sent = a["sent"]
    first, last = sent[0], sent[-1]
    timed = set(sent)
    oneway = [(s, lat, cpu) for s, lat, cpu in b["received"] if s in timed]
    rtt = [lat for s, lat in a["replies"] if s in timed]
    n = len(sent)
    b_cpu = (oneway[-1][2] - oneway[0][2]) / (len(oneway) - 1) if len(oneway) > 1 else None
    middleware, wait = VARIANTS[variant]
    return {
        "middleware": middleware,
        "wait": wait,
        "one_way": _summary_us([lat for _, lat, _ in oneway]),
        "round_trip": _summary_us(rtt),
        "sent": n,
        "received_b": len(oneway),
        "received_a": len(rtt),
        "lost_one_way": n - len(oneway),
        "lost_round_trip": n - len(rtt),
        "warmup_messages": a["warmup_sent"],
        "rate_hz_achieved": (n - 1) / ((last - first) / NS) if n > 1 else None,
        "cpu_us_per_msg_a": 1e6 * a["cpu_s"] / (n - 1) if n > 1 else None,
        "cpu_us_per_msg_b": None if b_cpu is None else 1e6 * b_cpu,
        "discovery_s": a["discovery_s"],
        "controller_ended_by_message": b["ended"],
    }


def _fmt(v: float | None, digits: int = 0) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def print_table(results: dict[str, dict[str, Any]]) -> None:
    """Print the results as a table."""
    head = (
        f"  {'middleware':<20} {'wait':<9} {'one-way p50':>11} {'p99':>7} {'max':>7}   {'rtt p50':>7} {'p99':>7}"
        f" {'max':>7}   {'sent':>5} {'recv B':>6} {'recv A':>6} {'lost':>5}   {'CPU A':>6} {'CPU B':>6}"
    )
    print(head)
    for variant, r in results.items():
        if "error" in r or "skipped" in r:
            print(f"  {variant:<20} {r.get('error') or r.get('skipped')}")
            continue
        o, t = r["one_way"], r["round_trip"]
        print(
            f"  {variant:<20} {r['wait']:<9} {_fmt(o['p50_us']):>11} {_fmt(o['p99_us']):>7} {_fmt(o['max_us']):>7}"
            f"   {_fmt(t['p50_us']):>7} {_fmt(t['p99_us']):>7} {_fmt(t['max_us']):>7}"
            f"   {r['sent']:>5} {r['received_b']:>6} {r['received_a']:>6} {r['lost_round_trip']:>5}"
            f"   {_fmt(r['cpu_us_per_msg_a']):>6} {_fmt(r['cpu_us_per_msg_b']):>6}"
        )
    print(
        "  (latencies [us]; recv B: states the controller received, recv A: answers the robot received,"
        " lost = sent - recv A; CPU: process time per message [us], A robot, B controller)"
    )


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line (the parent's, and the hidden options of its child processes)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=10.0, help="timed part [s] (default 10)")
    p.add_argument("--rate", type=float, default=100.0, help="JointState rate [Hz] (default 100)")
    p.add_argument("--warmup", type=float, default=1.0, help="warm-up after discovery, not counted [s] (default 1)")
    p.add_argument("--domain", type=int, default=42, help="DDS domain id (default 42)")
    p.add_argument("--discovery-timeout", type=float, default=20.0, help="longest wait for discovery [s]")
    p.add_argument("--only", default=",".join(VARIANTS), help=f"comma-separated variants of {', '.join(VARIANTS)}")
    p.add_argument("--zenoh-express", action="store_true", help="Zenoh publishers with express=True (no batching)")
    p.add_argument("--json", type=Path, help="write the numbers to this file")
    p.add_argument("--role", choices=("robot", "controller"), help=argparse.SUPPRESS)
    p.add_argument("--variant", choices=tuple(VARIANTS), help=argparse.SUPPRESS)
    p.add_argument("--port", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--result", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.rate <= 0 or args.seconds <= 0 or args.warmup < 0:
        p.error("--rate and --seconds must be positive, --warmup not negative")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark (parent) or one of its two processes (``--role``)."""
    args = parse_args(argv)
    if args.role:  # a child: write the result, then leave at once (no middleware teardown at interpreter exit)
        run = run_robot if args.role == "robot" else run_controller
        code = 0
        try:
            args.result.write_text(json.dumps(run(args)))
        except Exception as exc:  # noqa: BLE001 - reported to the parent through the log's last line
            import traceback

            traceback.print_exc()
            print(f"{type(exc).__name__}: {exc}")
            code = 1
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)

    variants = [v.strip() for v in args.only.split(",") if v.strip()]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        print(f"unknown variant(s) {', '.join(unknown)}; choose from {', '.join(VARIANTS)}", file=sys.stderr)
        return 2
    have = {m: importlib.util.find_spec(m) is not None for m in PIP_NAMES}
    load_start = [round(v, 2) for v in os.getloadavg()]
    print(
        f"middleware latency, robot <-> controller on loopback - Python {platform.python_version()}, "
        f"cyclonedds {_version('cyclonedds')}, eclipse-zenoh {_version('eclipse-zenoh')}, {os.cpu_count()} CPU(s)"
    )
    print(
        f"  {args.rate:g} Hz for {args.seconds:g} s after {args.warmup:g} s warm-up, JointState of "
        f"{len(TIAGO_JOINTS)} joints -> TwistStamped; load average at start {load_start}"
    )
    results: dict[str, dict[str, Any]] = {}
    for variant in variants:
        middleware, _ = VARIANTS[variant]
        if not have[middleware]:
            msg = f"not installed (pip install {PIP_NAMES[middleware]})"
        elif not have["cyclonedds"]:
            msg = "skipped: its payloads, mobman.ros2.messages' IdlStructs, need cyclonedds (pip install cyclonedds)"
        else:
            msg = ""
        if msg:
            results[variant] = {"skipped": msg}
            continue
        results[variant] = measure(variant, args)
    print_table(results)
    if args.json:
        doc = {
            "date": datetime.date.today().isoformat(),
            "python": platform.python_version(),
            "cyclonedds": _version("cyclonedds"),
            "eclipse_zenoh": _version("eclipse-zenoh"),
            "cpus": os.cpu_count(),
            "load_average_start": load_start,
            "load_average_end": [round(v, 2) for v in os.getloadavg()],
            "rate_hz": args.rate,
            "seconds": args.seconds,
            "warmup_s": args.warmup,
            "zenoh_express": args.zenoh_express,
            "results": results,
        }
        args.json.write_text(json.dumps(doc, indent=2))
    return 0 if all("error" not in r for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
