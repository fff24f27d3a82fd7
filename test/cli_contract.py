"""The keys of ``cdpr-reconfig check --json`` (docs/contract.md), shared by the check command's
tests and the criterion's reports."""

CHECK_KEYS = (
    "cables",
    "rank",
    "rank_extended",
    "solvable",
    "tensions",
    "tensions_feasible",
    "eigenvalues",
    "classification",
    "stable",
    "minimal_stable",
    "reason",
)
