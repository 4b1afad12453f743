"""Write the course notebooks (outputs stripped) from the cells below: ``python notebooks/_build.py``.

The notebooks are the source of truth for readers; this script is how they are kept consistent
(same budget cell, same viewer pattern). Edit here, rerun, and commit the .ipynb files.
``python notebooks/_build.py --out DIR`` writes them into DIR instead of ``notebooks/``
(``tests/test_docs.py`` does this to check that the committed notebooks are this script's output).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

SETUP = """\
%matplotlib inline
from pathlib import Path

import numpy as np

OUT = Path("output")  # HTML exports and saved results land here (ignored by git)
OUT.mkdir(exist_ok=True)"""

BUDGET = """\
import os

# UNDERACTUATED_NOTEBOOK_BUDGET sets the GA budget of this notebook:
#   "full"   (default) the scenario's own settings: the paper's population 100 x 300 generations
#   "medium" population 30 x 40 generations: a few minutes
#   "small"  population 8 x 3 generations on a 3 s horizon: seconds, for the tests
BUDGETS = {
    "full": {},
    "medium": {"population": 30, "generations": 40},
    "small": {"population": 8, "generations": 3, "T": 3.0, "segments": 15},
}
budget = os.environ.get("UNDERACTUATED_NOTEBOOK_BUDGET", "full")
if budget not in BUDGETS:
    raise ValueError(f"UNDERACTUATED_NOTEBOOK_BUDGET={budget!r}; use one of {sorted(BUDGETS)}")
overrides = BUDGETS[budget]
print("GA budget:", budget, overrides or "(the scenario's own)")"""

VIEWER_MD = """\
### In meshcat

`viz.Viewer()` starts a meshcat server on 127.0.0.1 (it never blocks); `jupyter_cell()` embeds it
below. The same scene is also written as a self-contained HTML file that opens in any browser
without a server. Red joints are passive, blue ones active; a green ring marks the joints the
active PSC regulates, and the label names it."""

CLOSE_MD = """\
When you are done, close the viewer (this stops its server; ending the kernel does too)."""


def md(text: str):
    return new_markdown_cell(text)


def code(text: str):
    return new_code_cell(text)


NOTEBOOKS: dict[str, list] = {}

NOTEBOOKS["01_arm_and_dynamics.ipynb"] = [
    md("""\
# 01 · An n-link arm and its dynamics

The toolkit works on any serial chain of revolute joints, some of them **passive** (no motor,
τ = 0). This notebook generates the paper's 3-link arm from an `ArmSpec`, looks at its URDF, and
inspects the two quantities every controller needs:

* the joint-space inertia **M(q)** (Pinocchio's CRBA), and
* the bias **h(q, v)** = Coriolis + centrifugal + gravity (+ joint friction) (Pinocchio's RNEA with zero acceleration),

so that the equations of motion read M(q) q̈ + h(q, v) = τ."""),
    code(SETUP),
    md("""\
## Generating an arm

`ArmSpec.uniform` describes n identical links; the paper's arm has l = 0.3 m, m = 0.3 kg, the
centre of mass at mid-link and joint 3 passive. `generate_urdf` writes a URDF that marks the
passive joint the way other tools expect (`effort="0"`, no `<transmission>`)."""),
    code("""\
from underactuated import Arm, ArmSpec, generate_urdf

spec = ArmSpec.uniform(3, passive=["joint3"], length=0.3, mass=0.3, com=0.15, name="paper_3r")
urdf = generate_urdf(spec)
print("\\n".join(urdf.splitlines()[:24]), "\\n...")"""),
    code("""\
arm = Arm.from_spec(spec)
print(arm.describe())"""),
    md("""\
## The inertia matrix M(q)

M is symmetric positive definite. For a planar arm it depends on the relative angles only, so
turning the whole arm (q1) leaves it unchanged."""),
    code("""\
q = np.array([0.3, -0.6, 1.1])
M = arm.mass_matrix(q)
print(np.array2string(M, precision=5))
print("symmetric:", np.allclose(M, M.T), "  eigenvalues:", np.linalg.eigvalsh(M).round(6))
print("independent of q1:", np.allclose(M, arm.mass_matrix(q + [1.0, 0.0, 0.0])))"""),
    code("""\
import matplotlib.pyplot as plt

angles = np.linspace(-np.pi, np.pi, 121)
Ms = arm.mass_matrix(np.stack([np.zeros_like(angles), np.zeros_like(angles), angles], axis=1))
fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
for (i, j) in [(0, 0), (0, 2), (1, 2), (2, 2)]:
    ax.plot(angles, Ms[:, i, j], label=f"M[{i + 1},{j + 1}]")
ax.set_xlabel("q3 [rad]  (q1 = q2 = 0)")
ax.set_ylabel("kg m²")
ax.legend()
fig"""),
    md("""\
The passive row M[3, :] is what couples the passive joint to the others: a partly stable
controller solves that row for the accelerations it does not regulate (notebook 02).

## The bias h(q, v)

In the horizontal plane (the paper's case) there is no gravity, so h(q, 0) = 0 and h is purely
Coriolis/centrifugal, quadratic in v."""),
    code("""\
v = np.array([0.5, -1.0, 2.0])
print("h(q, 0)  =", arm.bias(q, np.zeros(3)))
print("h(q, v)  =", arm.bias(q, v))
print("h(q, 2v) / h(q, v) =", (arm.bias(q, 2 * v) / arm.bias(q, v)).round(6))"""),
    md("""\
In a vertical plane h(q, 0) is the gravity torque g(q) = ∂V/∂q, which we check against a finite
difference of Pinocchio's potential energy. Any number of links works the same way; here a
5-link arm with joints 2 and 4 passive."""),
    code("""\
import pinocchio as pin

arm5 = Arm.from_spec(ArmSpec.uniform(5, passive=[1, 3], length=0.2, mass=0.2, plane="vertical"))
print(arm5.describe())
q5 = np.array([0.2, -0.4, 0.7, 0.1, -0.3])
g = arm5.bias(q5, np.zeros(5))

def V(q):
    return pin.computePotentialEnergy(arm5.model, arm5.model.createData(), q)

eps = 1e-6
g_fd = np.array([(V(q5 + eps * e) - V(q5 - eps * e)) / (2 * eps) for e in np.eye(5)])
print("g(q)        =", g.round(6))
print("dV/dq (FD)  =", g_fd.round(6))
assert np.allclose(g, g_fd, atol=1e-6)"""),
    md("""\
Forward dynamics (Pinocchio's ABA) inverts the equations of motion: with τ = M q̈ + h we get q̈ back."""),
    code("""\
qdd = np.array([1.0, -2.0, 0.5])
tau = arm.mass_matrix(q) @ qdd + arm.bias(q, v)
print("ABA(q, v, M q̈ + h) =", arm.forward_dynamics(q, v, tau).round(10))"""),
    md(VIEWER_MD),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.show(arm, q)
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(None, OUT / "01_arm.html", arm=arm, q=q)"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]

NOTEBOOKS["02_psc_and_rollout.ipynb"] = [
    md("""\
# 02 · Partly stable controllers and one switched rollout

With n joints of which m are actuated, a **partly stable controller** (PSC) regulates a set S of
m joints with a PD law and lets the other n − m joints move as the passive dynamics dictate.
There are C(n, m) of them. Switching between them over time is what lets an underactuated arm
reach a full goal state; the genetic algorithm (notebooks 03–05) chooses the switching sequence.
Here we build the family for the paper's arm and simulate one hand-made sequence."""),
    code(SETUP),
    code("""\
from underactuated import partly_stable_controllers, robots, simulate

arm = robots.load("paper-3r")
family = partly_stable_controllers(arm)  # the paper's gains kp = [4, 8, 14], kv = [2, 4, 2]
for psc in family:
    print(psc)
print("regulated-joint mask (C, n):\\n", family.regulated.astype(int))"""),
    md("""\
PSC 0 is the collocated one (it regulates the actuated joints q1, q2 and always exists); the
others regulate the passive q3 through the coupling row M[3, :], which must be well conditioned
(`singular_tol`, `singular_policy`).

## A switched rollout

Genes pick a PSC per segment of the horizon T (K = len(genes) equal segments). The PD laws pull
toward the goal q_d = [1, 1, 1] at rest, as in the paper's section 4.1."""),
    code("""\
genes = [2] * 25 + [1] * 5 + [0] * 20           # K = 50 segments over T = 10 s
x0 = np.zeros(6)
x_goal = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
tr = simulate(arm, family, genes, x0, x_goal, T=10.0, dt=0.01)
print("final q =", tr.q[-1].round(3), "  final q̇ =", tr.v[-1].round(3))
print("diverged:", tr.diverged, "  singular steps:", tr.singular_events)
print("passive torque is zero:", np.allclose(tr.tau[:, list(arm.passive)], 0.0))"""),
    code("""\
from underactuated import plots

plots.plot_joints(tr, x_goal, arm.passive)"""),
    code("plots.plot_timeline(tr, len(family))"),
    code("plots.plot_motion(arm, tr)"),
    md("""\
This hand-made sequence brings the actuated q1, q2 to the goal but leaves the passive q3 short:
finding a sequence that gets every joint there (and avoids obstacles) is the GA's job.
While a PSC is active, the joints it regulates obey ë + K_v ė + K_p e = 0: their error decays,
while the free joint drifts (or winds up, or diverges). Compare the three single-PSC rollouts:"""),
    code("""\
for k in range(len(family)):
    single = simulate(arm, family, [k] * 50, x0, x_goal)
    print(f"{family[k]}:  final q = {single.q[-1].round(3)}  diverged={single.diverged}")"""),
    md(VIEWER_MD),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.animate(tr, arm=arm, speed=1.0)   # returns at once; the browser plays it
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(tr, OUT / "02_rollout.html", arm=arm)"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]

NOTEBOOKS["03_paper_planning_obstacle.ipynb"] = [
    md("""\
# 03 · The paper's motion planning around an obstacle (section 4.1)

The paper's 3-link arm (joint 3 passive) goes from q = 0 at rest to q_d = [1, 1, 1] at rest in
T = 10 s, while keeping its links away from a circle of radius 0.06 m centred at (0.5, 0.5). A
genetic algorithm chooses which of the three PSCs is active in each of K = 50 segments. The paper
reports the final configuration (1.042, 1.022, 1.025).

The built-in scenario `paper-4.1-obstacle` holds every setting. The GA budget follows
`UNDERACTUATED_NOTEBOOK_BUDGET` (below): the full paper budget takes long on the Pinocchio
backend, `medium` a few minutes, `small` seconds (too little to solve the task: it is for tests)."""),
    code(SETUP),
    code(BUDGET),
    code("""\
from underactuated import load_scenario, optimize

scenario = load_scenario("paper-4.1-obstacle", **overrides)
print(scenario.description)
print(f"T = {scenario.T} s, K = {scenario.segments}, population {scenario.population}, "
      f"{scenario.generations} generations, constraint: {scenario.constraint}")"""),
    code("""\
result = optimize(scenario, seed=1, progress=False)
for key in ("final_q", "final_error", "min_clearance", "feasible", "switches", "rollouts", "wall_time_s"):
    print(f"{key:>14}: {result.metrics[key]}")
print("paper's final q: [1.042, 1.022, 1.025]")"""),
    md("## The paper's figures\n\nFig. 4: the GA history."),
    code("""\
from underactuated import plots

plots.plot_history(result.history)"""),
    md("Figs. 5–6: joint angles and velocities (passive joint dashed)."),
    code("plots.plot_joints(result.trajectory, np.asarray(scenario.goal), scenario.arm.passive)"),
    md("Fig. 7: the motion with the obstacle, and the PSC timeline."),
    code("plots.plot_motion(scenario.arm, result.trajectory, scenario.obstacles, scenario.path_points)"),
    code("plots.plot_timeline(result.trajectory, scenario.n_psc)"),
    md("The whole run (settings, metrics, trajectory, figures) can be saved and loaded back:"),
    code("""\
run_dir = result.save(OUT / "03_run", force=True)
print(sorted(p.name for p in run_dir.iterdir()))"""),
    md(VIEWER_MD),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.animate(result, speed=1.0)
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(result, OUT / "03_planning.html")"""),
    md("""\
The same file comes from the command line: `underactuated show output/03_run --html 03.html`
(or without `--html` to open a live viewer)."""),
    md(CLOSE_MD),
    code("viewer.close()"),
]

NOTEBOOKS["04_paper_tracking.ipynb"] = [
    md("""\
# 04 · The paper's trajectory tracking (section 4.2)

Now the tip must follow a **Cartesian path**: the arm goes from q = [-0.4, 0.5, -0.4] to
q_d = [0.4, -0.5, 0.4] at rest while its tip stays on the straight segment between its start and
end positions. The paper reports the final q = [0.41, -0.48, 0.42] with a maximum deviation of
0.019 m, which the scenario uses as its path tolerance."""),
    code(SETUP),
    code(BUDGET),
    code("""\
from underactuated import load_scenario, optimize

scenario = load_scenario("paper-4.2-tracking", **overrides)
print(scenario.description)
print("desired path (plane coordinates, m):\\n", scenario.path_points.round(4))"""),
    code("""\
result = optimize(scenario, seed=2, progress=False)
for key in ("final_q", "final_error", "max_path_deviation", "feasible", "switches", "rollouts"):
    print(f"{key:>18}: {result.metrics[key]}")
print("paper: final q [0.41, -0.48, 0.42], max deviation 0.019 m")"""),
    code("""\
from underactuated import plots

plots.plot_history(result.history)"""),
    code("plots.plot_joints(result.trajectory, np.asarray(scenario.goal), scenario.arm.passive)"),
    md("Fig. 11: the motion, the desired path (dashed) and the tip's trace."),
    code("plots.plot_motion(scenario.arm, result.trajectory, scenario.obstacles, scenario.path_points)"),
    code("""\
from underactuated.robot.collision import path_deviation

deviation = path_deviation(result.trajectory.tip, scenario.path_points)
print(f"max deviation {deviation.max():.4f} m at t = {result.trajectory.t[deviation.argmax()]:.2f} s")"""),
    md(VIEWER_MD + "\n\nThe desired path is drawn as a black rod, the tip's trace in orange."),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.animate(result, speed=2.0)   # twice real time
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(result, OUT / "04_tracking.html")"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]

NOTEBOOKS["05_four_links_two_passive.ipynb"] = [
    md("""\
# 05 · Four links, two passive joints, three obstacles

Nothing is specific to three links. The shipped arm `4r-2passive` has four 0.25 m links with
joints 2 and 4 passive, so there are C(4, 2) = 6 PSCs. We write our own scenario as a TOML file
(every key is documented in `underactuated.scenario`) with a circle, a rotated box and a capsule
in the way."""),
    code(SETUP),
    code(BUDGET),
    code('''\
import tempfile

toml = """
description = "4 links (joints 2 and 4 passive) around three obstacles"
robot = "4r-2passive"
x0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal = [1.2, 0.4, -0.6, 0.3, 0.0, 0.0, 0.0, 0.0]
T = 10.0
segments = 50
weights = [1e4, 1e4, 1e4, 1e4, 100.0, 100.0, 100.0, 100.0]
singular_policy = "collocated"   # fall back to the collocated PSC where M[P,U] is singular

[[obstacles]]
shape = "circle"
center = [0.55, 0.55]
radius = 0.06

[[obstacles]]
shape = "box"
center = [0.05, 0.75]
size = [0.15, 0.08]
angle = 0.4

[[obstacles]]
shape = "capsule"
center = [0.85, 0.35]
radius = 0.03
length = 0.15
angle = 1.2

[ga]
population = 60
generations = 100
"""
folder = Path(tempfile.mkdtemp())
path = folder / "four_links.toml"
path.write_text(toml)
print(path)'''),
    code("""\
from underactuated import load_scenario, optimize

scenario = load_scenario(path, **overrides)
arm = scenario.arm
print(arm.describe())
for psc in scenario.controllers:
    print(" ", psc)
q_start, q_goal = np.array(scenario.x0[:4]), np.array(scenario.goal[:4])
print("clearance at start and goal (m):", scenario.scene.clearance(np.stack([q_start, q_goal])).round(3))"""),
    code("""\
result = optimize(scenario, seed=3, progress=False)
for key in ("final_q", "final_error", "min_clearance", "feasible", "singular_events", "rollouts"):
    print(f"{key:>16}: {result.metrics[key]}")"""),
    code("""\
from underactuated import plots

plots.plot_history(result.history)"""),
    code("plots.plot_joints(result.trajectory, np.asarray(scenario.goal), arm.passive)"),
    code("plots.plot_motion(arm, result.trajectory, scenario.obstacles)"),
    code("plots.plot_timeline(result.trajectory, scenario.n_psc)"),
    md(VIEWER_MD),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.show(arm, q_goal, scenario=scenario)   # the goal pose among the obstacles
viewer.jupyter_cell()"""),
    code("""\
viewer.animate(result, speed=1.0, loop=True)  # the same viewer now plays the motion
viz.export_html(result, OUT / "05_four_links.html")"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]

NOTEBOOKS["06_example_robot_data_acrobot.ipynb"] = [
    md("""\
# 06 · A robot from example-robot-data: the double pendulum as an acrobot

Any URDF of a revolute chain works, meshes included. `example-robot-data` ships a double
pendulum; declaring its first joint passive turns it into an **acrobot** (the motor is at the
elbow). It hangs in a vertical plane, so gravity acts in the plane of motion, and its URDF has
joint damping, which the toolkit applies (Pinocchio parses it but does not apply it)."""),
    code(SETUP),
    code("""\
from underactuated import Arm, partly_stable_controllers, simulate

arm = Arm.from_example_robot_data("double_pendulum", passive=["joint1"])
print(arm.describe())
print("tip frame:", arm.tip_frame)"""),
    md("""\
Two PSCs: the collocated one regulates the elbow q2; the other regulates the passive shoulder q1
through the coupling row of M, letting the elbow move freely. Here q = 0 is upright and
q1 = π hangs down."""),
    code("""\
family = partly_stable_controllers(arm, kp=[20.0, 20.0], kv=[6.0, 6.0], singular_policy="collocated")
for psc in family:
    print(psc)"""),
    md("""\
## Short rollouts

From q1 = 0.3 rad near the top, first with the shoulder-regulating PSC toward the upright
q = [0, 0]: it balances the passive joint, but the unregulated elbow winds up — the internal
dynamics of a single PSC are not stable. Then a switched sequence to the hanging rest
[π, 0]: PSC 1 for the first half, the collocated PSC 0 for the second."""),
    code("""\
x0 = np.array([0.3, 0.0, 0.0, 0.0])
upright = simulate(arm, family, [1] * 10, x0, [0.0, 0.0, 0.0, 0.0], T=5.0)
print("PSC 1 only, toward upright: final q =", upright.q[-1].round(3))
tr = simulate(arm, family, [1] * 5 + [0] * 5, x0, [np.pi, 0.0, 0.0, 0.0], T=5.0)
print("switched, toward hanging: final q =", tr.q[-1].round(3), " peak |τ| =", np.abs(tr.tau).max(axis=0).round(2))"""),
    code("""\
from underactuated import plots

plots.plot_joints(tr, np.array([np.pi, 0.0]), arm.passive)"""),
    code("plots.plot_motion(arm, tr)"),
    md(VIEWER_MD + "\n\nThis URDF does not colour its joints, so the viewer adds discs in the split's colours."),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.animate(tr, arm=arm, controllers=family)
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(tr, OUT / "06_acrobot.html", arm=arm, controllers=family)"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]


NOTEBOOKS["07_robots_not_shipped.ipynb"] = [
    md("""\
# 7. Robots that are not shipped: a UR5 with a passive elbow, and an arm built in code

Nothing here comes from `robots/` or a scenario file. A `Scenario` is made in code from any
robot: an example-robot-data name (its loader finds the meshes), a URDF file, or an `Arm` built
in Python. Every setting is checked when the scenario is made, the run saves the robot's URDF
with it, and the saved run loads again anywhere."""),
    code(SETUP),
    code(BUDGET),
    md("""\
## A UR5 whose elbow is passive

`example-robot-data:ur5` with `passive=["elbow_joint"]`: six revolute joints, five actuated, so
C(6, 5) = 6 partly stable controllers. It is a spatial arm; the compiled kernel runs spatial
chains too (`backend_used` says which engine scores), about 80 times the batched Pinocchio
path. With obstacles, its mesh links would go to Pinocchio and coal (the kernel models capsule
links), and the log would say why."""),
    code("""\
from underactuated import Result, Scenario, optimize

ur5 = Scenario(
    robot="example-robot-data:ur5", passive=["elbow_joint"], name="ur5-passive-elbow",
    x0=[0.0] * 12, goal=[0.6, -0.6, 0.5, 0.0, 0.0, 0.0] + [0.0] * 6,
    weights=[1e3] * 6 + [10.0] * 6, kp=[8.0] * 6, kv=[4.0] * 6,
    T=2.0, segments=8,
    **({"population": 30, "generations": 20}
       | {k: v for k, v in overrides.items() if k in ("population", "generations")}))
print(ur5.arm.describe())
print("scored by:", ur5.backend_used)
for psc in ur5.controllers:
    print(psc)"""),
    code("""\
res = optimize(ur5, seed=0)
m = res.metrics
print("final error", round(m["final_error"], 4), "rad;", m["rollouts"], "rollouts in", round(m["wall_time_s"], 1), "s")
res.save(OUT / "07_ur5", force=True)
back = Result.load(OUT / "07_ur5")  # from the run directory alone
print("loaded back:", back.genes.tolist() == res.genes.tolist(), back.scenario.arm.name)"""),
    code("""\
from underactuated import plots

plots.plot_joints(res.trajectory, np.asarray(ur5.goal), ur5.arm.passive, ur5.arm.joint_names)"""),
    code("plots.plot_motion(ur5.arm, res.trajectory)  # a spatial arm: 3-D, world axes"),
    md("""\
## An arm built in code, with an obstacle and an extra cost

A 4-link planar arm with a passive second joint, an `Obstacle` object, and the compiled kernel
(planar chains). `PSC.torque` gives the torque a controller applies in one state, for running it
in another simulator or on hardware."""),
    code("""\
from underactuated import Arm, ArmSpec, Obstacle

arm = Arm.from_spec(ArmSpec.uniform(4, passive=[1], length=0.25, mass=0.25))
sc = Scenario(robot=arm, name="four-links-in-code", x0=[0.0] * 8, goal=[1.0, 0.5, 0.5, 0.3] + [0.0] * 4,
              weights=[1e4] * 4 + [100.0] * 4, obstacles=[Obstacle("circle", (0.55, 0.45), radius=0.05)],
              **({"T": 6.0, "segments": 30, "population": 60, "generations": 80} | overrides))
res4 = optimize(sc, seed=1)
m4 = res4.metrics
print("final error", round(m4["final_error"], 4), "rad, min clearance", round(m4["min_clearance"], 4), "m")
psc = sc.controllers[int(res4.genes[0])]
print(psc, "-> torque at the start:", psc.torque(np.zeros(4), np.zeros(4), sc.goal).round(3), "N m")"""),
    code("plots.plot_motion(sc.arm, res4.trajectory, sc.obstacles)"),
    md(VIEWER_MD),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.animate(res)
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(res, OUT / "07_ur5.html")"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]

NOTEBOOKS["08_spatial_arms.ipynb"] = [
    md("""\
# 8. Spatial arms: generated with joint axes, planned around a sphere

`ArmSpec(axes=..., directions=...)` (or `underactuated generate --axes z,x,y,z`) generates arms
whose joint axes are not parallel: each joint's axis in its own frame, each link's direction in
its own. Left out, the arm is the planar one, URDF byte for byte. Spatial arms plan exactly like
planar ones, on the compiled kernel (checked against Pinocchio and coal when it is built)."""),
    code(SETUP),
    code(BUDGET),
    code("""\
from underactuated import Arm, ArmSpec, robots

spec = robots.SPECS["spatial-4r"]  # the shipped spatial arm
print("axes:", spec.axes)
arm = robots.load("spatial-4r")
print(arm.describe())
print("planar?", arm.planar, "| PSCs:", arm.n_psc)
# parallel axes that are not z still make a planar arm
print("all-y arm planar?", Arm.from_spec(ArmSpec.uniform(3, passive=[2], axes="y")).planar)"""),
    md("""\
## The built-in `spatial-4r-obstacle`

Rest to rest from the straight arm to a pose whose joint-space straight line passes through a
sphere; the paper's weights, horizon, step and K (`underactuated run spatial-4r-obstacle`)."""),
    code("""\
from underactuated import load_scenario, optimize

sc = load_scenario("spatial-4r-obstacle", **overrides)
print(sc.description)
print("scored by:", sc.backend_used)
res = optimize(sc, seed=0)
m = res.metrics
print("final error", round(m["final_error"], 4), "rad; min clearance", round(m["min_clearance"], 4), "m;",
      m["rollouts"], "rollouts")"""),
    code("""\
from underactuated import plots

plots.plot_motion(sc.arm, res.trajectory, sc.obstacles)  # 3-D, world axes"""),
    code("plots.plot_joints(res.trajectory, np.asarray(sc.goal), sc.arm.passive, sc.arm.joint_names)"),
    md(VIEWER_MD),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.animate(res)
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(res, OUT / "08_spatial.html")"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]


NOTEBOOKS["09_acrobot_swingup.ipynb"] = [
    md("""\
# 09 · The standard acrobot: swing-up, hold, and a replay in MuJoCo

The field's standard underactuated benchmark is the acrobot of dfki's double_pendulum project
(design C.1, model 1.0). The shipped arm `acrobot-dfki` has its parameters; the built-in scenario
`acrobot-swingup` asks for hanging → upright in 10 s at dt = 0.002 s with the elbow within ±6 N m.

A plan here is a **controller** (`Result.controller()`): `ctrl(t, x) -> tau`, its batched form,
and `get_control_output(x, t)` in double_pendulum's argument order. After T it ends in an LQR
**hold** at the goal. The loop is then closed in the toolkit's simulator and in **MuJoCo**
compiling the run's own URDF (the `[mujoco]` extra)."""),
    code(SETUP),
    code(
        BUDGET
        + """
if budget == "small":
    overrides = {**overrides, "search.cmaes_rollouts": 200}"""
    ),
    code("""\
from underactuated import robots
from underactuated.control import convention, hanging_angle

arm = robots.load("acrobot-dfki")
print(arm.describe())
print("elbow effort limit:", arm.model.effortLimit[1], "N m")
# the toolkit measures q1 from the base's x axis (horizontal); double_pendulum from hanging down
print("hanging is q1 =", round(hanging_angle(arm), 6), "rad in the toolkit's angles")
dp = convention(arm, "double_pendulum")
print("upright in their angles:", dp.from_toolkit(np.array([np.pi / 2, 0, 0, 0])))"""),
    md("""\
## Planning by switching PSCs

The acrobot has C(2, 1) = 2 PSCs: the collocated one (regulate the elbow) and the other (regulate
the shoulder through the coupling). The precise search co-optimises their gains and switching
instants under the torque limit."""),
    code("""\
from underactuated import load_scenario, optimize

sc = load_scenario("acrobot-swingup", **overrides)
print(sc.description)
result = optimize(sc, seed=0)
m = result.metrics
print("final error", round(m["final_error"], 4), "rad; final |qd| max", round(m["final_velocity_max"], 4),
      "rad/s; peak torque", [round(t, 3) for t in m["peak_torque"]], "N m")"""),
    code("""\
import matplotlib.pyplot as plt

tr = result.trajectory
fig, ax = plt.subplots(figsize=(7, 2.5))
ax.plot(tr.t, tr.tau[:, 1], label="elbow torque")
for s in (-1, 1):
    ax.axhline(s * arm.model.effortLimit[1], color="k", ls="--", lw=0.8)
ax.set_xlabel("t (s)")
ax.set_ylabel("N m")
ax.legend()
print("within the limit at every step:", bool(np.all(np.abs(tr.tau[:, 1]) <= arm.model.effortLimit[1] + 1e-9)))"""),
    md("""\
## The plan as a controller, in two simulators

`Result.controller()` applies the simulator's law exactly, so its replay in the toolkit is the
saved trajectory; MuJoCo, compiling the run's `robot.urdf`, closes the same loop. The hold engages
at T; a switching plan that arrives only near upright may not be caught by it (the polish below
brings the arm to upright exactly)."""),
    code("""\
from underactuated.plant.replay import replay_run

try:
    rep = replay_run(result, engine="mujoco", hold=2.0)
except ImportError as exc:  # no [mujoco] extra: the toolkit's replay alone
    print(exc)
    rep = replay_run(result, engine="toolkit", hold=2.0)
for key in ("final_error", "final_velocity_max", "peak_torque", "held_error"):
    print(f"{key:20s}", {e: rep[e][key] for e in ("toolkit", "mujoco") if e in rep})"""),
    md("""\
## Polish with the torque box, then hold

With the `[oc]` extra, `underactuated polish RUN` (crocoddyl's box-constrained FDDP, the elbow
within ±6 N m) refines the switching plan to the upright goal, and
`underactuated replay RUN/polished --engine mujoco --hold 5` replays its feedback controller with
the hold. On this machine the polish of the full 10-s task takes about 10 minutes, so this
notebook runs it only with the full budget and crocoddyl installed."""),
    code("""\
try:
    from underactuated import polish
    polish.require_crocoddyl()
    can_polish = budget == "full"
except Exception as exc:  # PolishUnavailable: crocoddyl is not installed here
    print(exc)
    can_polish = False
if can_polish:
    polished = polish.polish(result)
    ctrl = polished.controller(result)
    print("polished final error", polished.metrics["final_error"], "peak torque", polished.metrics["peak_torque"])
else:
    ctrl = result.controller()
print(ctrl)"""),
    md(VIEWER_MD),
    code("""\
from underactuated import viz

viewer = viz.Viewer()
viewer.animate(result)
viewer.jupyter_cell()"""),
    code("""\
viz.export_html(result, OUT / "09_acrobot.html")"""),
    md(CLOSE_MD),
    code("viewer.close()"),
]


def build(out_dir: str | Path | None = None) -> list[Path]:
    """Write every notebook into ``out_dir`` (default: this folder); return the paths written."""
    folder = HERE if out_dir is None else Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, cells in NOTEBOOKS.items():
        nb = new_notebook(cells=cells)
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nb.metadata["language_info"] = {"name": "python"}
        for k, cell in enumerate(nb.cells):  # stable ids: rebuilding gives no diff
            cell["id"] = f"c{k:02d}"
        nbformat.validate(nb)
        path = folder / name
        nbformat.write(nb, path)
        written.append(path)
    return written


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Write the course notebooks (outputs stripped).")
    parser.add_argument("--out", default=None, metavar="DIR", help="output folder (default: notebooks/)")
    args = parser.parse_args()
    for p in build(args.out):
        print("wrote", p.relative_to(HERE.parent) if p.is_relative_to(HERE.parent) else p)
