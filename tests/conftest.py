import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

PROGRAMS = ROOT / "programs"


@pytest.fixture
def paper_program() -> Path:
    return PROGRAMS / "paper_ur10_line.yaml"


def at_rate(plan, rate_hz: float, velocities: bool = True):
    """``plan``'s program planned again with rows at ``rate_hz`` (what ``plan --rate`` writes):
    the rows, their exact velocities, and whether they pass."""
    from types import SimpleNamespace

    from cobotplan.plan import plan_program

    r = plan_program(plan.program, plan.method, rate_hz=rate_hz, velocities=velocities)
    return SimpleNamespace(trajectory=r.trajectory, velocities=r.rate.velocities if r.rate else None, ok=r.ok,
                           failures=r.findings, plan=r)


@pytest.fixture(scope="session")
def plans():
    """The plan of a program on the planner's grid (cached; asserted feasible)."""
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    cache = {}

    def get(path: Path):
        if path not in cache:
            cache[path] = plan_program(load_program(path))
            assert cache[path].ok, cache[path].findings
        return cache[path]

    return get


@pytest.fixture(scope="session")
def resampled():
    """The plan of a program at a rate (cached)."""
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    cache = {}

    def get(path: Path, rate: float, **kw):
        key = (path, rate, tuple(sorted(kw.items())))
        if key not in cache:
            cache[key] = plan_program(load_program(path), rate_hz=rate, **kw)
        return cache[key]

    return get


@pytest.fixture(scope="session")
def paper_plan():
    """The paper case planned on the planner's grid."""
    from cobotplan.plan import plan_program
    from cobotplan.program import load_program

    return plan_program(load_program(PROGRAMS / "paper_ur10_line.yaml"))


@pytest.fixture(scope="session")
def paper(paper_plan):
    """The paper case at the exports' default 125 Hz, with its exact velocities (a file's own
    ``paper`` fixture, as the report tests', takes precedence)."""
    r = at_rate(paper_plan, 125.0, velocities=True)
    assert r.ok, r.failures
    return r
