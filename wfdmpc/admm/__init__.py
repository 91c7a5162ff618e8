"""Distributed solution of the farm QP by ADMM (docs/design.md §5): pure math, no transport.

``agent.AdmmAgent`` (one turbine) and ``coordinator.AdmmCoordinator`` (the aggregator) talk
only through the plain messages of ``messages``; ``inprocess.InProcessADMM`` runs both in one
process under the FarmQPSolver contract.
"""
