import math

import mobman
from mobman.studies.interaction import errors_after
from mobman.studies.scenarios import preferred_reference_point
from mobman.viz.animation import export_run_html

robot = mobman.paper_robot()  # or mobman.tiago(), or mobman.load_urdf("my_robot.urdf", arm_joints=[...])
print(robot.summary())

pr = preferred_reference_point(robot)  # Pr, where the arm is at its most manipulable
path = mobman.LinePath(tuple(pr), math.radians(90), 0.5)  # the seed's case i: along +Y at 0.5 m/s
result = mobman.simulate_paper_mode(robot, path, pr)
print(mobman.summarize(result).line())

run = mobman.run_named("tiago", "circle")  # full mode: one coupled model, one whole-body law
ee_rms, _, pr_rms = errors_after(run, 2.0)
print(f"TIAGo, circle: end effector {ee_rms:.2e} m RMS, Pr {1e3 * pr_rms:.1f} mm from it")
print(run.save("results", "tiago_circle").npz)  # the log, and its metadata beside it in a .json
print(export_run_html(run, "results/tiago_circle.html"))  # a self-contained MeshCat animation
