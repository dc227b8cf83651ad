"""Peers that die: kill -9 the simulated robot, then the controller, then restart each, and time what the other says.

The simulated TIAGo (``mobman ros2 sim``) and mobman's controller (``mobman ros2 control``) run as two processes on
one DDS domain. Prints how long the surviving side took to stop the robot and say so, how long a restarted peer took
to be picked up (its start-up included), the exit codes, and every line the nodes said.

    python examples/ros2_faults.py
"""

import os
import signal
import time

from mobman.ros2.launch import NodeProcess

domain = ("--domain", str(150 + os.getpid() % 80))
nodes = []


def start(*args):
    nodes.append(NodeProcess(*args, *domain))
    return nodes[-1]


try:
    sim, control = start("sim", "--duration", "60"), start("control", "--duration", "60")
    control.wait_for("robot found: controlling", 60)
    time.sleep(2.0)
    sim.kill()
    print(f"kill -9 of the robot: the controller stopped it and said so after {control.wait_for('no state', 5):.3f} s")
    sim = start("sim", "--duration", "60")
    print(f"a new robot: picked up after {control.wait_for('is back', 60):.2f} s (its start-up included)")
    time.sleep(2.0)
    control.kill()
    print(f"kill -9 of the controller: the robot stopped and said so after {sim.wait_for('no command', 5):.3f} s")
    control = start("control", "--duration", "2")
    print(f"a new controller: the robot moves again after {sim.wait_for('commands again', 60):.2f} s (its start-up "
          "included)")  # fmt: skip
    print(f"the new controller's exit code after its 2 s: {control.finish(60)}")
    sim.process.send_signal(signal.SIGTERM)
    print(f"the robot's exit code after SIGTERM: {sim.finish(30)}")
finally:
    for node in nodes:
        node.kill()
print("what the nodes said:")
for node in nodes:
    for line in node.lines:
        print("   ", line)
