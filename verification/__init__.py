"""verification: analyses and reproductions of the paper (python-control checks, figures,
benchmark, report)."""
