"""The floor of a command built on cobotplan's frameworks: everything `plan` does but plan.

A typer app of the shape of cobotplan's (a callback with the global options, the seven commands
with the parameter kinds and counts of ``cobotplan plan``, ``check``, ``compare``, ``export``,
``report``, ``poses`` and ``ik``) whose ``plan`` reads a taught program with yaml's C loader,
validates it into a tree of eight pydantic models with the kinds of fields and rules the
program's schema has (strict finite numbers, per-axis unions, cross-field rules), prints the
plan table's ten columns with rich on stderr and writes a CSV header. It imports nothing of
cobotplan. benchmarks/bench.py pairs it with the import-only process: what it costs on top of
that is the share of `plan`'s start-up that belongs to typer, pydantic and rich themselves,
whatever cobotplan does.

    python benchmarks/floor.py plan programs/paper_ur10_line.yaml -o floor.csv
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Annotated, Literal

import numpy  # noqa: F401  (the planner's numerics; imported by the yardstick too)
import pinocchio  # noqa: F401  (the robot model; imported by the yardstick too)
import typer
import yaml
from pydantic import AfterValidator, AllowInfNan, BaseModel, ConfigDict, Field, Strict, field_validator, model_validator


def in_range(value: float) -> float:
    if abs(value) > 1e6:
        raise ValueError("must be within ±1e6")
    return value


CONFIG = ConfigDict(extra="forbid", frozen=True)
Finite = Annotated[float, Strict(), AllowInfNan(False), AfterValidator(in_range)]


class Units(BaseModel):
    model_config = CONFIG
    length: Literal["m", "mm"] = "m"
    angle: Literal["rad", "deg"] = "rad"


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


Positive = Annotated[Finite, Field(gt=0)]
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
    margin: Annotated[Finite, Field(ge=0)] = 0.0
    wrist: Annotated[Finite, Field(ge=0, lt=1.5)] = 0.0
    elbow: Annotated[Finite, Field(ge=0, lt=1.5)] = 0.0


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
    units: Units = Units()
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


class OutUnits(enum.StrEnum):
    SI = "si"
    DEG = "deg"


class Method(enum.StrEnum):
    LINEAR = "linear"
    REDUNDANT = "redundant"
    VARIATIONAL = "variational"
    CORRIDOR = "corridor"


def positive(value: float | None) -> float | None:
    if value is not None and not value > 0:
        raise typer.BadParameter("the rate must be positive")
    return value


app = typer.Typer(name="floor", no_args_is_help=True, pretty_exceptions_enable=False, rich_markup_mode=None)
Quiet = Annotated[bool, typer.Option("-q", "--quiet")]
Verbose = Annotated[bool, typer.Option("-v", "--verbose")]
Debug = Annotated[bool, typer.Option("--debug")]
ProgramArg = Annotated[Path, typer.Argument(help="Taught program.")]
MethodOpt = Annotated[Method | None, typer.Option("--method", "-m")]
OptPath = Annotated[Path | None, typer.Option()]
OptText = Annotated[str | None, typer.Option()]
Json = Annotated[bool, typer.Option("--json")]


@app.callback()
def main(ctx: typer.Context, version: Annotated[bool, typer.Option("--version", is_eager=True)] = False,
         quiet: Quiet = False, verbose: Verbose = False, debug: Debug = False):
    ctx.obj = -1 if quiet else (1 if verbose else 0)


@app.command()
def plan(
    ctx: typer.Context,
    program: ProgramArg,
    output: Annotated[str | None, typer.Option("-o", "--output")] = None,
    method: MethodOpt = None,
    initial_guess: Annotated[Guess, typer.Option("--initial-guess")] = Guess.ADMISSIBLE,
    rate: Annotated[float | None, typer.Option("--rate", callback=positive)] = None,
    velocities: Annotated[bool, typer.Option("--velocities")] = False,
    units: Annotated[OutUnits, typer.Option("--units")] = OutUnits.SI,
    plot: OptPath = None,
    quiet: Quiet = False,
    verbose: Verbose = False,
    debug: Debug = False,
):
    """Read, validate and report a program; plan nothing."""
    from rich.console import Console
    from rich.table import Table

    raw = yaml.load(program.read_text(), Loader=yaml.CSafeLoader)
    taught = Program.model_validate(raw)
    table = Table(title=taught.name, title_justify="left")
    for column in ("seg", "from -> to", "method", "min clearance m", "between rows m", "end joint err",
                   "path err mm", "samples", "solve s", "status"):
        table.add_column(column, justify="right")
    first, last = taught.waypoints[0].name, taught.waypoints[-1].name
    table.add_row("1", f"{first} -> {last}", taught.planner.method or "corridor", f"{0.2:.6f}", f"{0.2:.6f}",
                  f"{0.0:.1e}", f"{0.0:.4f}", "5068", f"{0.0:.3f}", "ok")
    Console(stderr=True, highlight=False, width=160).print(table)
    if output not in (None, "-"):
        Path(output).write_text("t," + ",".join(f"q{i}" for i in range(len(taught.waypoints[0].joints))) + "\n")


# The other commands, for typer to build as it builds cobotplan's: their parameters, not their work.
@app.command()
def check(programs: Annotated[list[Path], typer.Argument()], json_out: Json = False, quiet: Quiet = False,
          verbose: Verbose = False, debug: Debug = False):
    """Check programs (stub)."""


@app.command()
def compare(program: ProgramArg, json_out: Json = False, plot: OptPath = None, methods: OptText = None,
            quiet: Quiet = False, verbose: Verbose = False, debug: Debug = False):
    """Compare methods (stub)."""


@app.command()
def export(program: ProgramArg, urscript: OptPath = None, cart_csv: OptPath = None, rosbag: OptPath = None,
           ros2: OptPath = None, rate: Annotated[float, typer.Option()] = 125.0,
           servoj_t: Annotated[float | None, typer.Option()] = None, lookahead: Annotated[float, typer.Option()] = 0.1,
           gain: Annotated[float, typer.Option()] = 300.0, start_output: Annotated[str, typer.Option()] = "0",
           cart_delay: Annotated[float | None, typer.Option()] = None, max_points: Annotated[int, typer.Option()] = 0,
           rail_joint: OptText = None, topic: Annotated[str, typer.Option()] = "/trajectory", method: MethodOpt = None,
           quiet: Quiet = False, verbose: Verbose = False, debug: Debug = False):
    """Export (stub)."""


@app.command()
def report(program: ProgramArg, output: Annotated[Path, typer.Option("-o")] = Path("report.html"),
           method: MethodOpt = None, quiet: Quiet = False, verbose: Verbose = False, debug: Debug = False):
    """Report (stub)."""


@app.command()
def poses(program: ProgramArg, json_out: Json = False, quiet: Quiet = False, verbose: Verbose = False,
          debug: Debug = False):
    """Poses (stub)."""


@app.command()
def ik(program: OptPath = None, model: OptText = None, flange: Annotated[str, typer.Option()] = "tool0",
       mount: OptText = None, tcp: OptText = None, units: OptText = None, world: OptText = None,
       pendant: OptText = None, cart: OptText = None, near: OptText = None,
       branch: Annotated[int | None, typer.Option()] = None, name: OptText = None, json_out: Json = False,
       quiet: Quiet = False, verbose: Verbose = False, debug: Debug = False):
    """IK (stub)."""


if __name__ == "__main__":
    app()
