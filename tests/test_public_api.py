"""Another project's use of the toolkit, through the public names of ``underactuated`` alone:
an arm built in code, a scenario with obstacles and a cost term, a search stopped by its
callback, the run saved, moved and loaded, and the controller called for one state."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import underactuated as ua


def test_a_project_drives_the_toolkit_through_the_public_api(tmp_path):
    arm = ua.Arm.from_spec(ua.ArmSpec.uniform(3, passive=[2], length=0.3, mass=0.3))
    xml = ua.generate_urdf(ua.ArmSpec.uniform(3, passive=[2], length=0.3, mass=0.3))
    from_text = ua.Scenario(robot=xml, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1] * 6, T=1.0, segments=4)
    assert from_text.arm.n == 3  # URDF XML text is a robot too
    sc = ua.Scenario(
        robot=arm,
        name="mine",
        x0=[0] * 6,
        goal=[1, 1, 1, 0, 0, 0],
        weights=[1e4] * 3 + [100] * 3,
        obstacles=[ua.Obstacle("circle", (0.5, 0.5), radius=0.06)],
        T=2.0,
        segments=8,
        population=10,
        generations=30,
        cost_terms=["cost_terms:final_speed"],
    )
    seen = []
    res = ua.optimize(sc, seed=0, callback=lambda line: seen.append(line) or line.generation == 3, progress=False)
    assert isinstance(res, ua.Result) and res.metrics["stopped"] == "callback" and len(seen) == 3
    res.save(tmp_path / "run")
    shutil.move(tmp_path / "run", tmp_path / "elsewhere")
    back = ua.Result.load(tmp_path / "elsewhere")
    assert back.genes.tolist() == res.genes.tolist() and back.scenario.arm.urdf == arm.urdf
    psc = back.scenario.controllers[int(back.genes[0])]
    tau = psc.torque(back.trajectory.q[0], back.trajectory.v[0], sc.goal)
    np.testing.assert_allclose(tau, back.trajectory.tau[0], atol=1e-12)  # what the run applied
    with pytest.raises(ua.ScenarioError):
        ua.Scenario(robot=arm, x0=[0] * 6, goal=[0] * 6, weights=[1] * 6, obstacles=[{"shape": "circle"}])
