"""Checks of the generated C controller: verify (C against CasADi against numpy), faults in the loop, soak."""
