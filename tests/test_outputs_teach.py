"""The text of ``cobotplan poses`` and ``cobotplan ik`` (cobotplan.outputs.teach): the poses table on stderr in the
program's units, the ik table and notes on stderr, and the waypoint line on stdout that pastes into a program (it
loads, and puts the TCP at the pose) with its name quoted when it must be."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yaml
from test_teach import UR10E, csv_of, euler_matrix, invoke, poses_json, write

from cobotplan.program import load_program
from cobotplan.robot import robot_for


def test_poses_table_goes_to_stderr_in_the_programs_units():
    result = invoke(["poses", UR10E])
    assert result.exit_code == 0 and result.stdout == ""
    err = result.stderr
    assert "ur10e-tool-mm-deg: ur10e, TCP [0, 0, 150] mm, rpy [0, 0, 0] deg" in err
    assert "world mm, deg" in err and "pendant mm, rad" in err and "clearance mm" in err
    doc = poses_json(UR10E)
    a = doc["waypoints"][0]
    assert f"{a['tcp_world'][0] * 1e3:.3f}" in err and f"{math.degrees(a['tcp_world'][3]):.4f}" in err
    assert f"{a['tcp_base_pendant'][0]:.2f}" in err and f"{a['clearance'] * 1e3:.3f}" in err
    assert "left/up/noflip" in err


@pytest.mark.parametrize("first", [True, False], ids=["as_the_start", "appended"])
def test_the_pasted_waypoint_line_loads_and_puts_the_tcp_at_the_pose(tmp_path, first):
    world = [1000, 235, 1367, 159.774, -2.0318, -26.1109]
    result = invoke(["ik", "--program", UR10E, "--cart", "1100", "--world", csv_of(world), "--near", "B"])
    assert result.exit_code == 0
    line = result.stdout.strip()
    assert line.startswith("- {name: P1, joints: [1100, ") and line.endswith("]}") and "\n" not in line
    text = UR10E.read_text()
    if first:  # replace waypoint A by the pasted line
        start = text.index("  - name: A")
        text = text[:start] + "  " + line + "\n" + text[text.index("  - name: B"):]
        index = 0
    else:
        text = text + "  " + line[:-1] + ", move: line, duration: 10}\n"
        index = 2
    prog = load_program(write(tmp_path, text))
    assert prog.waypoints[index].name == "P1"
    robot = robot_for(prog)
    tcp = robot.tcp_in_world(prog.waypoints[index].joints)
    target = pin.SE3(euler_matrix(*np.radians(world[3:])), np.array(world[:3]) / 1000)
    assert np.linalg.norm(tcp.translation - target.translation) < 1e-6
    assert np.linalg.norm(pin.log3(tcp.rotation.T @ target.rotation)) < 1e-6
    check = invoke(["check", tmp_path / "prog.yaml"])
    assert check.exit_code in (0, 1) and "error" not in check.stderr  # a valid program


def test_the_waypoint_name_is_free_and_quoted_when_it_must_be(tmp_path):
    res = invoke(["ik", "--program", UR10E, "--cart", "500", "--near", "A", "--pendant",
                  "-221.05,124.48,1567.08,-0.1519,0.6326,-2.7638"])
    assert res.stdout.startswith("- {name: P1, joints: [500, -70.7589")
    renamed = UR10E.read_text().replace("name: A", "name: P1")
    res = invoke(["ik", "--program", write(tmp_path, renamed), "--cart", "500", "--near", "P1", "--pendant",
                  "-221.05,124.48,1567.08,-0.1519,0.6326,-2.7638"])
    assert res.stdout.startswith("- {name: P2, ")
    for name in ("pick 1", "true", "7", "a:b"):
        res = invoke(["ik", "--model", "ur10e", "--cart", "0", "--world", "0.8,0.2,0.5,0,3.14,0", "--name", name])
        assert res.exit_code == 0 and yaml.safe_load(res.stdout)[0]["name"] == name


def test_ik_table_and_notes_go_to_stderr():
    res = invoke(["ik", "--program", UR10E, "--cart", "500", "--near", "A", "--pendant",
                  "-221.05,124.48,1567.08,-0.1519,0.6326,-2.7638"])
    err = " ".join(res.stderr.split())
    assert "ur10e, TCP [0, 0, 150] mm, rpy [0, 0, 0] deg, cart at 500 mm: closed-form IK, 4 of 8 branches reach" in err
    assert ("TCP as the pendant shows it: x, y, z [-221.05, 124.48, 1567.08] mm; rx, ry, rz [-0.1519, 0.6326, "
            "-2.7638] rad") in err
    assert "(singularity.radius 200 mm + margin 10 mm)" in err
    assert "branch 4 (left/up/noflip), the nearest to --near, as a waypoint on stdout:" in err
    assert err.count("does not reach the pose") == 4
