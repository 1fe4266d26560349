"""The floor of a command built on cobotplan's frameworks: everything `plan` does but plan.

A typer command with the parameter kinds of ``cobotplan plan`` (a path argument, an optional
string, enums, an optional float with a callback, flags, an optional path) reads a taught
program with yaml, validates it into a tree of eight pydantic models with the kinds of fields
and rules the program's schema has, prints a one-row rich table on stderr and writes a CSV
header. It imports nothing of cobotplan. benchmarks/bench.py pairs it with the import-only
process: what it costs on top of that is the share of `plan`'s start-up that belongs to
typer, pydantic and rich themselves, whatever cobotplan does.

    python benchmarks/floor.py programs/paper_ur10_line.yaml -o floor.csv
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated, Literal

import numpy  # noqa: F401  (the planner's numerics; imported by the yardstick too)
import pinocchio  # noqa: F401  (the robot model; imported by the yardstick too)
import typer
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

CONFIG = ConfigDict(extra="forbid", frozen=True)
Finite = Annotated[float, Field(allow_inf_nan=False)]


class Placement(BaseModel):
    model_config = CONFIG
    xyz: tuple[Finite, Finite, Finite] = (0.0, 0.0, 0.0)
    rpy: tuple[Finite, Finite, Finite] = (0.0, 0.0, 0.0)


class Robot(BaseModel):
    model_config = CONFIG
    model: str | None = None
    urdf: str | None = None
    flange: str = "tool0"
    mount: Placement = Placement()
    tcp: Placement | None = None

    @model_validator(mode="after")
    def one_source(self):
        if (self.model is None) == (self.urdf is None):
            raise ValueError("give robot.model or robot.urdf")
        return self


Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Limits = tuple[Finite, Finite] | tuple[tuple[Finite, Finite], ...]
Rate = Positive | tuple[Positive, ...]


class Cart(BaseModel):
    model_config = CONFIG
    axes: tuple[Literal["x", "y"], ...] = ("x",)
    limits: Limits
    max_velocity: Rate | None = None
    max_acceleration: Rate | None = None

    @field_validator("limits")
    @classmethod
    def ordered(cls, value):
        pairs = value if isinstance(value[0], tuple) else (value,)
        if any(low >= high for low, high in pairs):
            raise ValueError("lower limit must be below upper limit")
        return value


class Singularity(BaseModel):
    model_config = CONFIG
    radius: Positive
    margin: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    wrist: Annotated[float, Field(ge=0, lt=1.5)] = 0.0
    elbow: Annotated[float, Field(ge=0, lt=1.5)] = 0.0


class Planner(BaseModel):
    model_config = CONFIG
    method: Literal["corridor", "variational", "linear", "redundant", "clik"] | None = None
    step: Positive
    alpha: Positive = 0.01


class Waypoint(BaseModel):
    model_config = CONFIG
    name: str
    joints: Annotated[tuple[Finite, ...], Field(min_length=7, max_length=8)]
    pose: tuple[Finite, Finite, Finite, Finite, Finite, Finite] | None = None
    move: Literal["line", "arc"] | None = None
    via: tuple[Finite, Finite, Finite] | None = None
    duration: Positive | None = None
    timing: Literal["linear", "quintic", "trapezoidal"] | None = None

    @model_validator(mode="after")
    def via_matches_move(self):
        if (self.via is not None) != (self.move == "arc"):
            raise ValueError("an arc needs a via point, and only an arc has one")
        return self


class Program(BaseModel):
    model_config = CONFIG
    version: Literal[1]
    name: str | None = None
    units: dict[str, str] = {}
    robot: Robot
    cart: Cart
    singularity: Singularity
    planner: Planner
    waypoints: Annotated[tuple[Waypoint, ...], Field(min_length=2)]

    @field_validator("waypoints")
    @classmethod
    def timed(cls, waypoints):
        if any(w.duration is None for w in waypoints[1:]):
            raise ValueError("every waypoint after the first needs a duration")
        return waypoints


class Guess(enum.StrEnum):
    ADMISSIBLE = "admissible"
    LINEAR = "linear"


class Units(enum.StrEnum):
    SI = "si"
    DEG = "deg"


def positive(value: float | None) -> float | None:
    if value is not None and not value > 0:
        raise typer.BadParameter("the rate must be positive")
    return value


app = typer.Typer(add_completion=False, pretty_exceptions_enable=False, rich_markup_mode=None)


@app.command()
def plan(
    program: Annotated[Path, typer.Argument(help="Taught program.")],
    output: Annotated[str | None, typer.Option("-o", "--output")] = None,
    method: Annotated[str | None, typer.Option("--method", "-m")] = None,
    initial_guess: Annotated[Guess, typer.Option("--initial-guess")] = Guess.ADMISSIBLE,
    rate: Annotated[float | None, typer.Option("--rate", callback=positive)] = None,
    velocities: Annotated[bool, typer.Option("--velocities")] = False,
    units: Annotated[Units, typer.Option("--units")] = Units.SI,
    plot: Annotated[Path | None, typer.Option("--plot")] = None,
    quiet: Annotated[bool, typer.Option("-q", "--quiet")] = False,
    verbose: Annotated[bool, typer.Option("-v", "--verbose")] = False,
    debug: Annotated[bool, typer.Option("--debug")] = False,
):
    """Read, validate and report a program; plan nothing."""
    from rich.console import Console
    from rich.table import Table

    raw = yaml.safe_load(program.read_text())
    taught = Program.model_validate(raw)
    table = Table(title=taught.name)
    for column in ("seg", "from -> to", "method", "status"):
        table.add_column(column)
    first, last = taught.waypoints[0].name, taught.waypoints[-1].name
    table.add_row("1", f"{first} -> {last}", taught.planner.method or "corridor", "ok")
    Console(stderr=True, width=160).print(table)
    if output not in (None, "-"):
        Path(output).write_text("t," + ",".join(f"q{i}" for i in range(len(taught.waypoints[0].joints))) + "\n")


if __name__ == "__main__":
    app()
