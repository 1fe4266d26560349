"""``cobotplan poses`` and ``cobotplan ik`` on the command line: number lists and ``--near`` in every written form,
``-q``, and bad input as one clear usage error each (exit 2, the exact message, nothing on stdout), an invalid
program as a located error."""

from __future__ import annotations

import numpy as np
import pytest
from test_teach import UR10E, csv_of, invoke, write

from cobotplan.program import load_program


def test_poses_of_an_invalid_program_is_a_located_error(tmp_path):
    text = UR10E.read_text().replace("model: ur10e", "model: ur10f")
    result = invoke(["poses", write(tmp_path, text)])
    assert result.exit_code == 2 and result.stdout == ""
    assert result.stderr.startswith(f"error: {tmp_path / 'prog.yaml'}:7:10: robot.model: unknown model 'ur10f'; "
                                    "did you mean 'ur10")


PENDANT_A = "-221.05,124.48,1567.08,-0.1519,0.6326,-2.7638"


PROG = ["--program", str(UR10E)]


def test_number_lists_take_commas_spaces_and_brackets():
    lines = {invoke(["ik", "-q", "--model", "ur10e", "--cart", "0", "--world", text]).stdout
             for text in ("0.8,0.2,0.5,0,3.14,0", "0.8 0.2 0.5 0 3.14 0", "[0.8, 0.2, 0.5, 0, 3.14, 0]")}
    assert len(lines) == 1 and next(iter(lines)).startswith("- {name: P1, joints: [0, ")


def test_near_takes_a_name_six_joints_or_a_waypoints_joints_list():
    a = load_program(UR10E).waypoints[0].joints
    written = [a[0] * 1000, *np.degrees(a[1:])]
    lines = {invoke(["ik", "-q", *PROG, "--cart", "500", "--pendant", PENDANT_A, "--near", near]).stdout
             for near in ("A", csv_of(written[1:]), csv_of(written), "[" + ", ".join(map(str, written)) + "]")}
    assert lines == {"- {name: P1, joints: [500, -70.758924, -98.95996, 40.110355, -57.300558, 91.390747, "
                     "-1.780381]}\n"}


def test_ik_quiet_prints_only_the_waypoint():
    res = invoke(["ik", "-q", "--program", UR10E, "--cart", "500", "--near", "A", "--pendant",
                  "-221.05,124.48,1567.08,-0.1519,0.6326,-2.7638"])
    assert res.exit_code == 0 and res.stderr == "" and res.stdout.count("\n") == 1


@pytest.mark.parametrize("args, message", [
    ([*PROG, "--cart", "500", "--world", "1,2,3"],
     "--world: has 3 values, needs 6 (give x,y,z,phi,theta,psi in mm and deg)"),
    ([*PROG, "--cart", "500", "--world", "a,2,3,4,5,6"],
     "--world: 'a' is not a number (give x,y,z,phi,theta,psi in mm and deg)"),
    ([*PROG, "--cart", "500", "--pendant", "1,2,3,4,5,inf"],
     "--pendant: 'inf' is not a finite number (give x,y,z in mm and rx,ry,rz in rad, as the pendant shows them)"),
    ([*PROG, "--cart", "500", "--world", "1e300 0 0 0 0 0"],
     "--world: '1e300' is out of the supported range [-1e+06, 1e+06] (give x,y,z,phi,theta,psi in mm and deg)"),
    ([*PROG, "--cart", "500", "--world", ""], "--world: '' is not a number (give x,y,z,phi,theta,psi in mm and deg)"),
    ([*PROG, "--cart", "nan", "--pendant", PENDANT_A],
     "--cart: 'nan' is not a finite number (give the cart position in mm)"),
    ([*PROG, "--cart", "5000", "--pendant", PENDANT_A],
     "--cart: 5000 mm is outside cart.limits [0, 1500] mm (give a cart position inside the travel)"),
    ([*PROG, "--cart", "500,0", "--pendant", PENDANT_A],
     "--cart: has 2 values, needs 1 (give the cart position in mm)"),
    ([*PROG, "--pendant", PENDANT_A], "--cart: no cart position given (give --cart X in mm)"),
    ([*PROG, "--cart", "500"],
     "--world: no pose given (give --world x,y,z,phi,theta,psi or --pendant x,y,z,rx,ry,rz)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--world", "1,2,3,4,5,6"],
     "--pendant: give --world or --pendant, not both (give --world x,y,z,phi,theta,psi or --pendant x,y,z,rx,ry,rz)"),
    ([*PROG, "--cart", "500", "--world", "5000,0,0,0,0,0"],
     "--world: no IK branch of ur10e reaches the pose: its wrist centre would be 4522.17 mm from the shoulder, "
     "beyond what the upper arm (612.7 mm) and the forearm (571.55 mm) span (check the pose, its units and the "
     "cart position)"),
    ([*PROG, "--cart", "500", "--world", "500,0,1000,0,0,0"],
     "--world: no IK branch of ur10e reaches the pose: its wrist centre would be 0 mm from joint 1's axis, inside "
     "the shoulder offset (174.15 mm) (check the pose, its units and the cart position)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--branch", "0"],
     "--branch: branch 0 does not reach the pose (give one of 2, 3, 4, 5)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--branch", "8"],
     "--branch: there is no branch 8: a UR arm has branches 0..7 (give one of 2, 3, 4, 5)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--name", ""],
     "--name: the waypoint's name must not be empty (give a name, e.g. --name P3)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--name", "B"],
     "--name: the program already has a waypoint 'B' (names must differ) (give a new name, or leave --name out "
     "for the first free Pn)"),
    ([*PROG, "--cart", "500", "--world", "[1000,235,1367,159.774,-2.0318,-26.1109"],
     "--world: '[1000,235,1367,159.774,-2.0318,-26.1109' has unbalanced brackets (give x,y,z,phi,theta,psi in mm "
     "and deg, with or without one pair of [])"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--near", "C"],
     "--near: no waypoint 'C' in the program (give a waypoint's name (A, B) or six joints in deg)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--near", "1,2,3"],
     "--near: has 3 values, needs 6 or 7 (give six arm joints q1,...,q6 in deg, a waypoint's joints list, or a "
     "waypoint's name)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--units", "mm,deg"],
     "--units: goes with --model; with --program the program gives the robot and its units (remove --units, or "
     "edit the program)"),
    ([*PROG, "--cart", "500", "--pendant", PENDANT_A, "--model", "ur10e"],
     "--model: give --program or --model, not both (give --program PROGRAM to take the robot from a program, or "
     "--model MODEL)"),
    (["--cart", "500", "--pendant", PENDANT_A],
     "--program: no robot given (give --program PROGRAM to take the robot from a program, or --model MODEL)"),
    (["--model", "ur10e", "--cart", "0", "--world", "0.8,0,0.5,0,3.14,0", "--units", "cm,deg"],
     "--units: 'cm,deg' is not LENGTH,ANGLE (give m or mm, then rad or deg, e.g. --units mm,deg)"),
    (["--model", "ur10e", "--cart", "0", "--world", "0.8,0,0.5,0,3.14,0", "--tcp", "0,0,0.1"],
     "--tcp: has 3 values, needs 6 (give x,y,z,roll,pitch,yaw in m and rad, e.g. --tcp 0,0,0,0,0,0)"),
    (["--model", "ur10e", "--cart", "0", "--world", "0.8,0,0.5,0,3.14,0", "--mount", "0,0,0,0.5,0,0"],
     "--mount: joint 1's axis is tilted 28.6 deg from world z; only upright (rpy [0, 0, yaw]) or inverted "
     "(rpy [pi, 0, yaw]) mounts are supported"),
    (["--model", "ur10e", "--cart", "0", "--world", "0.8,0,0.5,0,3.14,0", "--flange", "tool9"],
     "--flange: no frame 'tool9' in the model (frames: universe, base_link, base, shoulder_pan_joint, "
     "shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint, tool0, ee_link)"),
])
def test_bad_ik_input_is_one_clear_usage_error(args, message):
    result = invoke(["ik", *args])
    assert result.exit_code == 2 and result.stdout == ""
    assert " ".join(result.stderr.split()) == f"error: {message}"


def test_an_unknown_model_suggests_the_closest():
    result = invoke(["ik", "--model", "ur10x", "--cart", "0", "--world", "0.8,0,0.5,0,3.14,0"])
    assert result.exit_code == 2
    assert result.stderr.startswith("error: --model: unknown model 'ur10x'; did you mean 'ur10'?")


def test_an_invalid_program_given_to_ik_is_a_located_error(tmp_path):
    text = UR10E.read_text().replace("max_velocity: 250", "max_velocity: -250")
    result = invoke(["ik", "--program", write(tmp_path, text), "--cart", "500", "--pendant", PENDANT_A])
    assert result.exit_code == 2 and result.stdout == ""
    assert result.stderr.startswith(f"error: {tmp_path / 'prog.yaml'}:11:17: cart.max_velocity:")
