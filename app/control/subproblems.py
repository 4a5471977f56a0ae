"""The kinematic sub-problems of a controller, one table each: SMPC (Eq. 28), HMPC (Eq. 27) and the
fallback chain of SPEC section 3 (the exact-penalty form, then the same problem with the second QP
solver), in the order a sample tries them.

A row says what a sub-problem is (its role, its form, its solver, whose :func:`success_rule` judges
a solve) and the event recorded where it ran and failed, in the log's words and the job page's
(served by ``GET /api/health``). The composition (app.control.algorithm1), both evaluations and the
events read their sub-problems here and nowhere else. The native batch (app.control.fused) can only
apply the bound test, also to the second solver's solves, which it runs in CasADi's virtual machine.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

Role = Literal["soft", "hard", "fallback", "backup"]  # SMPC; HMPC; the exact-penalty form; it on the second solver
Solver = Literal["run", "backup"]  # the run's solver (solver.name), or the second QP solver (app.control.pmpc)
T = TypeVar("T")
WARM_START = ("x0", "lam_x0", "lam_g0")  # a sub-problem's primal and dual warm start (Remark 6)


@dataclass(frozen=True)
class SubProblem:
    """One kinematic sub-problem of a controller's chain and the event of its failure."""

    name: str
    role: Role
    soft: bool  # its form: the soft one (Eq. 28; the exact-penalty weights as a fallback) or HMPC's (Eq. 27)
    solver: Solver
    event: str  # the event's kind where it ran and failed
    detail: str  # the event's detail: {status} the solver's word, {next} the next sub-problem's solver
    meaning: str  # the event in words, for the job page

    @property
    def ran(self) -> str:
        """Its record's flag: it ran at this sample (1/0)."""
        return f"{self.name[0]}_ran"

    @property
    def ok(self) -> str:
        """Its record's flag: it ran and succeeded (1/0)."""
        return f"{self.name[0]}_ok"

    @property
    def warm(self) -> tuple[str, ...]:
        """The names of its warm start (:data:`WARM_START`) in the carried state."""
        return tuple(f"{self.name}_{key}" for key in WARM_START)

    def carried(self, warm_start: Mapping[str, T]) -> dict[str, T]:
        """Its problem's ``warm_start`` arrays (by :data:`WARM_START`) under their carried names."""
        return {name: warm_start[key] for name, key in zip(self.warm, WARM_START, strict=True)}


def success_rule(solver: str) -> Literal["bound test", "statistics"]:
    """How a solve of ``solver`` is judged: daqp's bound test (app.control.mpc.feasible: the point
    meets every bound; daqp's statistics cost a call), every other solver's own statistics."""
    return "bound test" if solver == "daqp" else "statistics"


class Chain(Sequence[SubProblem]):
    """A controller's sub-problems, in the order a sample tries them."""

    def __init__(self, *rows: SubProblem) -> None:
        self.rows = rows
        self.by_name = {row.name: row for row in rows}

    def __getitem__(self, i: int) -> SubProblem:  # type: ignore[override]
        return self.rows[i]

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[SubProblem]:
        return iter(self.rows)

    def role(self, role: Role) -> SubProblem:
        """Its sub-problem of ``role`` (one of each: SMPC, HMPC)."""
        (row,) = (row for row in self.rows if row.role == role)
        return row

    @property
    def hard(self) -> tuple[SubProblem, ...]:
        """HMPC and its fallbacks, in the order tried."""
        return tuple(row for row in self.rows if row.role != "soft")

    def carried(self, mpcs: Mapping[str, Any]) -> dict[str, Any]:
        """The warm starts of the problems ``mpcs`` (app.control.mpc.KinematicMPC, by name) under their carried names."""
        return {name: a for row in self.rows for name, a in row.carried(mpcs[row.name].warm_start).items()}

    @property
    def flags(self) -> tuple[str, ...]:
        """Its record's flags: each sub-problem's ran, then ok."""
        return tuple(flag for row in self.rows for flag in (row.ran, row.ok))

    def events(
        self, failed: Mapping[str, bool], status: Mapping[str, str], solvers: Mapping[str, str]
    ) -> list[tuple[str, str]]:
        """The events ``(kind, detail)`` of a sample whose sub-problems ``failed`` (ran and did not
        succeed, by name), with each one's solver ``status`` and each one's solver's name."""
        out = []
        for i, row in enumerate(self.rows):
            if failed[row.name]:
                following = solvers[self.rows[i + 1].name] if i + 1 < len(self.rows) else ""
                out.append((row.event, row.detail.format(status=status[row.name], next=following)))
        return out


# The rows: name, role, its form soft, its solver, the event of its failure: kind, detail, meaning
SMPC = SubProblem("smpc", "soft", True, "run", "smpc_failed", "SMPC {status}; velocity held",
                  "SMPC found no solution; the previous velocity command was held")  # fmt: skip
HMPC = SubProblem("hmpc", "hard", False, "run", "hmpc_infeasible", "HMPC {status}; exact-penalty fallback",
                  "HMPC had no solution within the hard attitude bounds; its exact-penalty (soft) form was solved "
                  "instead")  # fmt: skip
RESCUE = SubProblem("rescue", "fallback", True, "run", "fallback_retried", "fallback {status}; retried with {next}",
                    "the exact-penalty fallback failed and was retried with another solver")  # fmt: skip
BACKUP = SubProblem("backup", "backup", True, "backup", "fallback_failed", "fallback {status}; velocity held",
                    "the fallback failed too; the previous velocity command was held")  # fmt: skip

PMPC_CHAIN = Chain(SMPC, HMPC, RESCUE, BACKUP)  # the PMPC-FTTSMC's (Algorithm 1)
MPC_SMC_CHAIN = Chain(HMPC, RESCUE, BACKUP)  # the MPC-SMC baseline's: HMPC alone, with the same fallbacks
NO_CHAIN = Chain()  # the mpc baseline's: one NLP, no kinematic sub-problem
