"""Scenarios, simulation, the independent numpy reference, figures and the ``nnbs`` CLI.

Kept import-light on purpose: ``validation.scenarios.schema`` and ``validation.oracle.reference`` import neither
CasADi nor ``symbolic``, so the reference stays independent of the code it checks.
"""
