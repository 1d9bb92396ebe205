"""The independent plain-numpy reference (no CasADi, no ``symbolic``): the oracle of the tests and of ``nnbs verify``."""
